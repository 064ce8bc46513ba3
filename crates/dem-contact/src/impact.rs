//! A two-body impact simulator: pure physics, no files.
//!
//! Used by the verification tests and by `cargo xtask impact`. Body *i* is a solid sphere; body
//! *j* is another solid sphere or a fixed plane (`z = 0`, outward normal `+z`). The contact normal
//! from *i* to *j* is `−z`, the plane of incidence is `x–z`, and spins are about `y`.
//!
//! # Integration
//! Velocity Verlet in LIGGGHTS's order: half kick, drift, force from the new positions and the
//! half-step velocities, half kick. Default time step: [`DEFAULT_STEPS_PER_CRITICAL_TIME`] steps
//! per critical time step of the law (finer than a bulk run needs: these are verification runs;
//! the dashpot sees half-step velocities, a first-order error which at 100 steps per Rayleigh
//! time still moved the rebound of an e = 0.05 impact by 1 %).
//!
//! # Outputs (Chung & Ooi 2011 definitions)
//! Velocities are taken when the bodies have separated (overlap below minus the law's range):
//! - normal restitution `−u'·n / u·n`, `u` the relative velocity of the centres;
//! - tangential restitution `c'_x / c_x`, `c` the relative velocity of the contact points
//!   (`u + ω_i × R_i n + ω_j × R_j n`); `None` when the incoming `c_x` is zero;
//! - rebound angle `atan(u'_x / |u'_n|)` of the centres' relative velocity, from the normal;
//! - rebound spin `ω_i · y`;
//! - contact time: from the first to the last step with a non-zero force.

use nalgebra::Vector3;
use serde::Serialize;

use crate::kinematics::BodyMotion;
use crate::material::require_positive;
use crate::{ContactForce, ContactLaw, Kinematics, Material, PairCoefficients, ParamError};

/// Steps per critical time step when no time step is given.
pub const DEFAULT_STEPS_PER_CRITICAL_TIME: f64 = 200.0;

/// The fewest steps a contact must last when the time step is given: fewer do not resolve the
/// force's rise and fall, and the rebound comes out as noise (a step of 1e-3 s across a 5e-5 s
/// contact once gave a restitution of 182).
pub const MIN_STEPS_PER_CONTACT: f64 = 20.0;

/// The largest number of steps an impact may take before it is reported as not separating.
pub const MAX_STEPS: u64 = 50_000_000;

/// A rigid solid sphere.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Sphere {
    /// Centre (m).
    pub centre: Vector3<f64>,
    /// Velocity (m/s).
    pub velocity: Vector3<f64>,
    /// Angular velocity (rad/s).
    pub angular_velocity: Vector3<f64>,
    /// Radius (m).
    pub radius: f64,
    /// Mass (kg).
    pub mass: f64,
    /// Moment of inertia about any axis through the centre (kg m²).
    pub moment_of_inertia: f64,
}

impl Sphere {
    /// A solid sphere of `radius` and `density` at rest at the origin.
    pub fn solid(radius: f64, density: f64) -> Self {
        let mass = density * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
        Self {
            centre: Vector3::zeros(),
            velocity: Vector3::zeros(),
            angular_velocity: Vector3::zeros(),
            radius,
            mass,
            moment_of_inertia: 0.4 * mass * radius * radius,
        }
    }

    fn motion(&self) -> BodyMotion {
        BodyMotion {
            centre: self.centre,
            velocity: self.velocity,
            angular_velocity: self.angular_velocity,
        }
    }

    fn kick(
        &mut self,
        force: &Vector3<f64>,
        torque: &Vector3<f64>,
        gravity: &Vector3<f64>,
        half_dt: f64,
    ) {
        self.velocity += (force / self.mass + gravity) * half_dt;
        self.angular_velocity += torque * (half_dt / self.moment_of_inertia);
    }

    /// Kinetic energy, translational plus rotational (J).
    pub fn kinetic_energy(&self) -> f64 {
        0.5 * self.mass * self.velocity.norm_squared()
            + 0.5 * self.moment_of_inertia * self.angular_velocity.norm_squared()
    }
}

/// Body *j* of a two-body system.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Partner {
    /// Another sphere.
    Sphere(Sphere),
    /// The fixed plane `z = 0` with outward normal `+z`.
    Wall,
}

/// A sphere and its partner stepping in time under one contact law.
#[derive(Debug)]
pub struct TwoBodySystem<'law, L: ContactLaw> {
    law: &'law L,
    pair: L::Pair,
    /// Body *i*.
    pub body: Sphere,
    /// Body *j*.
    pub partner: Partner,
    /// Gravity acting on the spheres (m/s²).
    pub gravity: Vector3<f64>,
    /// Time step (s).
    pub dt: f64,
    /// Time since the start (s).
    pub time: f64,
    history: L::History,
    force: ContactForce,
    kinematics: Kinematics,
}

impl<'law, L: ContactLaw> TwoBodySystem<'law, L> {
    /// A system ready to step, with the contact force at its initial state evaluated.
    ///
    /// # Errors
    /// [`ParamError::OutOfRange`] for a non-positive `dt` or coincident sphere centres.
    pub fn new(
        law: &'law L,
        pair: L::Pair,
        body: Sphere,
        partner: Partner,
        gravity: Vector3<f64>,
        dt: f64,
    ) -> Result<Self, ParamError> {
        require_positive("dt", dt)?;
        let kinematics = contact_kinematics(&body, &partner, dt)?;
        let mut system = Self {
            law,
            pair,
            body,
            partner,
            gravity,
            dt,
            time: 0.0,
            history: L::History::default(),
            force: ContactForce::ZERO,
            kinematics,
        };
        system.force = system.law.force(&system.pair, &system.kinematics, &mut system.history);
        Ok(system)
    }

    /// The contact force of the current state.
    pub fn force(&self) -> &ContactForce {
        &self.force
    }

    /// The contact kinematics of the current state.
    pub fn kinematics(&self) -> &Kinematics {
        &self.kinematics
    }

    /// The contact history of the current state.
    pub fn history(&self) -> &L::History {
        &self.history
    }

    /// Advances one time step (velocity Verlet).
    ///
    /// # Errors
    /// [`ParamError::OutOfRange`] if the sphere centres come to coincide.
    pub fn step(&mut self) -> Result<(), ParamError> {
        let half_dt = 0.5 * self.dt;
        self.kick_all(half_dt);
        self.body.centre += self.body.velocity * self.dt;
        if let Partner::Sphere(other) = &mut self.partner {
            other.centre += other.velocity * self.dt;
        }
        self.kinematics = contact_kinematics(&self.body, &self.partner, self.dt)?;
        self.force = self.law.force(&self.pair, &self.kinematics, &mut self.history);
        self.kick_all(half_dt);
        self.time += self.dt;
        Ok(())
    }

    fn kick_all(&mut self, half_dt: f64) {
        let force = self.force;
        self.body.kick(&force.force, &force.torque_i, &self.gravity, half_dt);
        if let Partner::Sphere(other) = &mut self.partner {
            other.kick(&-force.force, &force.torque_j, &self.gravity, half_dt);
        }
    }

    /// Kinetic energy of the moving bodies (J).
    pub fn kinetic_energy(&self) -> f64 {
        self.body.kinetic_energy()
            + match &self.partner {
                Partner::Sphere(other) => other.kinetic_energy(),
                Partner::Wall => 0.0,
            }
    }
}

fn contact_kinematics(body: &Sphere, partner: &Partner, dt: f64) -> Result<Kinematics, ParamError> {
    match partner {
        Partner::Wall => Ok(Kinematics::against_wall(
            body.radius,
            body.mass,
            &body.motion(),
            Vector3::zeros(),
            Vector3::z(),
            dt,
        )),
        Partner::Sphere(other) => {
            let bodies = crate::BodyPair {
                radius_i: body.radius,
                radius_j: other.radius,
                mass_i: body.mass,
                mass_j: other.mass,
            };
            Kinematics::between(bodies, &body.motion(), &other.motion(), dt).ok_or(
                ParamError::OutOfRange {
                    parameter: "sphere centres",
                    value: 0.0,
                    allowed: "a non-zero distance between the centres",
                },
            )
        }
    }
}

/// What body *j* of an impact is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PartnerSetup {
    /// A second solid sphere, approaching at the same speed from the opposite side.
    Sphere {
        /// Its radius (m).
        radius: f64,
        /// Its material.
        material: Material,
    },
    /// A fixed plane of the given material ([`Material::rigid`] for the benchmarks).
    Wall {
        /// The wall's material.
        material: Material,
    },
}

/// One two-body impact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImpactSetup {
    /// Radius of sphere *i* (m).
    pub radius: f64,
    /// Material of sphere *i*.
    pub material: Material,
    /// Body *j*.
    pub partner: PartnerSetup,
    /// Pair coefficients.
    pub coefficients: PairCoefficients,
    /// Speed of each moving body (m/s); two spheres approach each other, each at this speed.
    pub speed: f64,
    /// Incidence angle from the surface normal (rad), 0 = head-on, in `[0, π/2)`.
    pub incidence_angle: f64,
    /// Initial spin of sphere *i* about `y` (rad/s); a partner sphere gets the same spin, so the
    /// two contact points slide against each other (by symmetry each sphere then meets the
    /// mid-plane as in a sphere–wall impact).
    pub spin: f64,
    /// Time step (s); `None` uses [`DEFAULT_STEPS_PER_CRITICAL_TIME`].
    pub dt: Option<f64>,
}

/// The results with the keys of `cargo xtask impact --json`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ImpactSummary {
    /// Largest overlap (m).
    pub max_overlap_m: f64,
    /// Largest compressive normal force (N).
    pub max_normal_force_n: f64,
    /// Duration of the non-zero force (s).
    pub contact_time_s: f64,
    /// `−u'·n / u·n` of the centres.
    pub normal_restitution: f64,
    /// Contact-point tangential velocity after over before (`None` if it was zero before).
    pub tangential_restitution: Option<f64>,
    /// Rebound angle of the centres' relative velocity from the normal (degrees).
    pub rebound_angle_deg: f64,
    /// Spin of sphere *i* about `y` after the impact (rad/s).
    pub rebound_spin_rad_s: f64,
    /// Time step used (s).
    pub dt_s: f64,
    /// Steps taken.
    pub steps: u64,
}

/// The summary plus the bodies before and after.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ImpactReport {
    /// The headline figures.
    pub summary: ImpactSummary,
    /// Sphere *i* at first touch.
    pub initial_body: Sphere,
    /// Body *j* at first touch.
    pub initial_partner: Partner,
    /// Sphere *i* after separation.
    pub final_body: Sphere,
    /// Body *j* after separation.
    pub final_partner: Partner,
    /// Kinetic energy before (J).
    pub initial_kinetic_energy: f64,
    /// Kinetic energy after (J).
    pub final_kinetic_energy: f64,
    /// Time integral of the compressive (pushing) part of the normal force (N s).
    pub compressive_normal_impulse: f64,
    /// Time integral of the tensile (pulling) part of the normal force (N s), ≥ 0: the dashpot's
    /// pull at the end of an impact for laws that do not clip it, or cohesion.
    pub tensile_normal_impulse: f64,
}

/// Why an impact could not be simulated.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ImpactError {
    /// A parameter outside its range.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The overlap grew beyond the smaller radius: the bodies are far too soft for the speed.
    #[error(
        "the overlap reached {overlap} m, more than the smaller radius {radius} m: the bodies are \
         too soft for this speed"
    )]
    ExcessiveOverlap {
        /// The overlap reached (m).
        overlap: f64,
        /// The smaller radius (m).
        radius: f64,
    },
    /// A given time step above the law's critical step for these bodies.
    #[error(
        "time step {dt:e} s exceeds the law's critical time step {critical:e} s for these \
         bodies, so the contact cannot be resolved; use at most {suggested:e} s (the default, \
         without --dt, is the critical step / 200)"
    )]
    UnstableTimeStep {
        /// The time step given (s).
        dt: f64,
        /// The law's critical time step (s).
        critical: f64,
        /// A step that resolves the contact (s).
        suggested: f64,
    },
    /// A given time step too coarse for the contact it simulated.
    #[error(
        "the contact lasted {steps} steps of {dt:e} s ({contact_time:e} s): at least \
         {MIN_STEPS_PER_CONTACT} steps are needed to resolve it, so the results would be \
         meaningless; use at most {suggested:e} s"
    )]
    UnresolvedContact {
        /// Steps with a non-zero force.
        steps: u64,
        /// The time step given (s).
        dt: f64,
        /// The contact's duration (s).
        contact_time: f64,
        /// A step that resolves it: the duration / (10 × the minimum) (s).
        suggested: f64,
    },
    /// The bodies were still together after [`MAX_STEPS`] steps (e.g. held by cohesion).
    #[error("the bodies did not separate within {steps} steps of {dt} s")]
    NoSeparation {
        /// Steps taken.
        steps: u64,
        /// The time step (s).
        dt: f64,
    },
}

/// Sets up the two bodies touching at the origin, sphere *i* above.
fn initial_bodies(setup: &ImpactSetup) -> (Sphere, Partner) {
    let (sin, cos) = setup.incidence_angle.sin_cos();
    let incoming = Vector3::new(sin, 0.0, -cos) * setup.speed;
    let spin = Vector3::new(0.0, setup.spin, 0.0);
    let mut body = Sphere::solid(setup.radius, setup.material.density);
    body.centre = Vector3::new(0.0, 0.0, setup.radius);
    body.velocity = incoming;
    body.angular_velocity = spin;
    let partner = match setup.partner {
        PartnerSetup::Wall { .. } => Partner::Wall,
        PartnerSetup::Sphere { radius, material } => {
            let mut other = Sphere::solid(radius, material.density);
            other.centre = Vector3::new(0.0, 0.0, -radius);
            other.velocity = -incoming;
            other.angular_velocity = spin;
            Partner::Sphere(other)
        }
    };
    (body, partner)
}

impl ImpactSetup {
    /// Checks the setup's own parameters (the law checks the materials).
    ///
    /// # Errors
    /// [`ParamError::OutOfRange`] naming the parameter.
    pub fn validate(&self) -> Result<(), ParamError> {
        require_positive("radius", self.radius)?;
        if let PartnerSetup::Sphere { radius, .. } = self.partner {
            require_positive("radius2", radius)?;
        }
        require_positive("speed", self.speed)?;
        if !(self.incidence_angle >= 0.0 && self.incidence_angle < std::f64::consts::FRAC_PI_2) {
            return Err(ParamError::OutOfRange {
                parameter: "angle",
                value: self.incidence_angle.to_degrees(),
                allowed: "[0, 90) degrees",
            });
        }
        if !self.spin.is_finite() {
            return Err(ParamError::OutOfRange {
                parameter: "spin",
                value: self.spin,
                allowed: "finite",
            });
        }
        if let Some(dt) = self.dt {
            require_positive("dt", dt)?;
        }
        Ok(())
    }
}

/// Relative velocity of the contact points at zero overlap, `c = u + ω_i × R_i n + ω_j × R_j n`.
fn contact_point_velocity(body: &Sphere, partner: &Partner) -> Vector3<f64> {
    let normal = -Vector3::z();
    let own = body.velocity + body.angular_velocity.cross(&(normal * body.radius));
    match partner {
        Partner::Wall => own,
        Partner::Sphere(other) => {
            own - (other.velocity + other.angular_velocity.cross(&(-normal * other.radius)))
        }
    }
}

fn centre_relative_velocity(body: &Sphere, partner: &Partner) -> Vector3<f64> {
    match partner {
        Partner::Wall => body.velocity,
        Partner::Sphere(other) => body.velocity - other.velocity,
    }
}

/// Simulates one impact with `law` until the bodies separate.
///
/// # Errors
/// [`ImpactError::Param`] for bad parameters (naming them), [`ImpactError::NoSeparation`] if the
/// bodies stay together; with a given `dt`, [`ImpactError::UnstableTimeStep`] above the law's
/// critical step and [`ImpactError::UnresolvedContact`] when the contact lasted fewer than
/// [`MIN_STEPS_PER_CONTACT`] steps.
pub fn simulate_impact<L: ContactLaw>(
    law: &L,
    setup: &ImpactSetup,
) -> Result<ImpactReport, ImpactError> {
    setup.validate()?;
    let partner_material = match setup.partner {
        PartnerSetup::Sphere { material, .. } | PartnerSetup::Wall { material } => material,
    };
    let pair = law.pair(&setup.material, &partner_material, &setup.coefficients)?;
    let (body, partner) = initial_bodies(setup);
    let bodies = contact_kinematics(&body, &partner, 1.0)?.bodies;
    let critical = law.critical_time_step(&pair, &bodies);
    let dt = match setup.dt {
        Some(dt) => {
            if dt > critical {
                return Err(ImpactError::UnstableTimeStep {
                    dt,
                    critical,
                    suggested: critical / DEFAULT_STEPS_PER_CRITICAL_TIME,
                });
            }
            dt
        }
        None => critical / DEFAULT_STEPS_PER_CRITICAL_TIME,
    };
    let range = law.interaction_range(&pair, &bodies);
    let mut system = TwoBodySystem::new(law, pair, body, partner, Vector3::zeros(), dt)?;
    let normal = -Vector3::z();
    let mut max_overlap = 0.0_f64;
    let mut max_normal_force = 0.0_f64;
    let mut first_force_time: Option<f64> = None;
    let mut last_force_time = 0.0;
    let mut touched = false;
    let mut steps = 0_u64;
    let mut compressive_impulse = 0.0;
    let mut tensile_impulse = 0.0;
    loop {
        if steps >= MAX_STEPS {
            return Err(ImpactError::NoSeparation { steps, dt });
        }
        system.step()?;
        steps += 1;
        let overlap = system.kinematics().overlap;
        let force = system.force();
        touched |= overlap > 0.0;
        let smaller_radius =
            system.kinematics().bodies.radius_i.min(system.kinematics().bodies.radius_j);
        if overlap > smaller_radius {
            return Err(ImpactError::ExcessiveOverlap { overlap, radius: smaller_radius });
        }
        max_overlap = max_overlap.max(overlap);
        let normal_force = force.normal_component(&normal);
        max_normal_force = max_normal_force.max(normal_force);
        compressive_impulse += normal_force.max(0.0) * dt;
        tensile_impulse += (-normal_force).max(0.0) * dt;
        if force.force != Vector3::zeros() {
            first_force_time.get_or_insert(system.time);
            last_force_time = system.time;
        }
        // Moving apart along the current normal (it turns in oblique sphere–sphere impacts).
        let separating = centre_relative_velocity(&system.body, &system.partner)
            .dot(&system.kinematics().normal)
            <= 0.0;
        if touched && overlap <= -range && separating && force.force == Vector3::zeros() {
            break;
        }
    }
    let before_u = centre_relative_velocity(&body, &partner);
    let after_u = centre_relative_velocity(&system.body, &system.partner);
    let before_c = contact_point_velocity(&body, &partner);
    let after_c = contact_point_velocity(&system.body, &system.partner);
    let tangential_scale = before_u.norm() + (before_c - before_u).norm();
    let tangential_restitution =
        (before_c.x.abs() > 1e-12 * tangential_scale).then(|| after_c.x / before_c.x);
    let contact_time = first_force_time.map_or(0.0, |first| last_force_time - first + dt);
    let contact_steps = (contact_time / dt).round() as u64;
    if setup.dt.is_some() && touched && (contact_steps as f64) < MIN_STEPS_PER_CONTACT {
        return Err(ImpactError::UnresolvedContact {
            steps: contact_steps,
            dt,
            contact_time,
            suggested: contact_time / (10.0 * MIN_STEPS_PER_CONTACT),
        });
    }
    let summary = ImpactSummary {
        max_overlap_m: max_overlap,
        max_normal_force_n: max_normal_force,
        contact_time_s: contact_time,
        normal_restitution: -after_u.dot(&normal) / before_u.dot(&normal),
        tangential_restitution,
        rebound_angle_deg: after_u.x.atan2(-after_u.dot(&normal)).to_degrees(),
        rebound_spin_rad_s: system.body.angular_velocity.y,
        dt_s: dt,
        steps,
    };
    Ok(ImpactReport {
        summary,
        initial_body: body,
        initial_partner: partner,
        final_body: system.body,
        final_partner: system.partner,
        initial_kinetic_energy: body.kinetic_energy()
            + match partner {
                Partner::Sphere(other) => other.kinetic_energy(),
                Partner::Wall => 0.0,
            },
        final_kinetic_energy: system.kinetic_energy(),
        compressive_normal_impulse: compressive_impulse,
        tensile_normal_impulse: tensile_impulse,
    })
}

//! Rolling resistance, each model named by the reference whose equations it reproduces.
//!
//! `μr` values do not transfer between these models or between codes: a result must say which
//! model it used (the composite's [`describe`](crate::Composite::describe) prints the whole
//! set-up: model, reference, lever, viscous ratio, caps).
//!
//! # Constant directional torque (`cdt`, EDEM "Standard Rolling Friction")
//! `τ_i = −μr Fn⁺ R_i ω̂_i`, a pure torque on body *i*, where (Altair EDEM help, "Standard Rolling
//! Friction Model") `R_i` is "the distance of the contact point from the center of mass" and
//! `ω̂_i` "the unit angular velocity vector of the object at the contact point". For a rigid
//! clump `ω̂_i` is the body's unit angular velocity and `R_i = |oᵢ + aᵢ n|`, with `oᵢ` the
//! touching sphere's centre relative to the clump's centre of mass and `aᵢ = Rᵢ − δ R*/Rᵢ` the
//! distance from that sphere's centre to the contact point ([`Kinematics::body_levers`]); a
//! single sphere has `R_i = aᵢ`. Body *j* receives its own `−μr Fn⁺ R_j ω̂_j` (nothing on a
//! wall), so the pair's torques need not balance, as in EDEM. Zero torque on a body at rest.
//! Cheap, but it chatters at rest: nothing stops the torque from reversing the spin within one
//! step.
//!
//! [`ConstantDirectionalTorqueSphereLever`] keeps this project's engine revisions ≤ 7 lever,
//! `R_i` = the touching sphere's radius, so that older results can be reproduced
//! (`rolling_lever: sphere`); it is not EDEM's model for clumps.
//!
//! # Elastic–plastic spring–dashpot (`epsd`: Ai et al. 2011, LIGGGHTS `epsd`, EDEM "Type C")
//! LIGGGHTS-PUBLIC `src/rolling_model_epsd.h`, `calcRollTorque`:
//! - relative rolling rate `ω_r = ω_i − ω_j` without its normal (torsion) part;
//! - spring torque `M_k` (history) grows by `−k_r ω_r Δt` with `k_r = 2.25 k_n μr² R*²` (`k_n`
//!   from the normal model, the secant `Fn/δ` for Hertz);
//! - capped at full mobilisation `μr R* Fn⁺`;
//! - viscous part `M_d = −C_r ω_r`, `C_r = η_r 2 √(I_r k_r)`, switched off at full
//!   mobilisation (Ai's `f = 0`), with `1/I_r = Σ 1/(1.4 m_k R_k²)` (a wall contributes
//!   nothing);
//! - body *j* receives `−(M_k + M_d)`.
//!
//! Where this differs from `rolling_model_epsd.h`, and why:
//! - the spring is turned into the current tangent plane each step, keeping its length (Ai et
//!   al.'s incremental scheme); LIGGGHTS keeps it as it is;
//! - the caps use `Fn⁺ = max(Fn, 0)`; LIGGGHTS uses `|Fn|` (they differ only while a damped
//!   contact pulls at the end of an impact);
//! - the total (spring plus dashpot) is capped at `μr R* Fn⁺` as well: without it a rising normal
//!   force briefly put a fast-rolling sphere into the elastic regime and the dashpot stopped it
//!   2 % early. LIGGGHTS leaves the dashpot uncapped.
//!
//! The rolling spring is softer than the normal one, `k_r / I_r ≤ 1.6 μr² k_n / m*`, so for
//! `μr < 0.79` the normal law's time step also bounds it.
//!
//! # LIGGGHTS `epsd2` (Iwashita & Oda 1998 stiffness)
//! LIGGGHTS-PUBLIC `src/rolling_model_epsd2.h`, `calcRollTorque`, reproduced exactly:
//! - the same relative rolling rate `ω_r` (torsion removed);
//! - spring torque `M = M_old − k_r ω_r Δt` with `k_r = k_t R*²`, `k_t` the tangential stiffness of
//!   the normal model (`8 G* √(R* δ)` for Hertz–Mindlin); `R* = R_i` against a wall;
//! - `|M| ≤ μr R* |Fn|`, `Fn` the normal model's force with its damping (LIGGGHTS' `cdata.Fn`);
//!   the capped spring is the new history;
//! - no viscous torque at all, and the stored spring is not turned into the new tangent plane
//!   (`rolling_model_epsd2.h` adds the increment to the stored torque as it is);
//! - body *j* receives `−M`.
//!
//! For a clump the radii are those of the touching spheres and the angular velocities those of
//! the bodies, as in LIGGGHTS `fix multisphere`.

use nalgebra::Vector3;

use crate::lanes::{
    self, KinematicsLanes, LANES, LaneArch, Lanes, NormalResponses, RollingTorques, Vector3s,
};
use crate::material::require_non_negative;
use crate::submodels::rotate_into_plane;
use crate::{
    Kinematics, NormalResponse, PairCoefficients, ParamError, RollingModel, RollingTorque,
};

/// No rolling resistance.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct NoRolling;

impl RollingModel for NoRolling {
    type Pair = ();
    type History = ();
    const NAME: &'static str = "none";

    fn pair(&self, _coefficients: &PairCoefficients) -> Result<(), ParamError> {
        Ok(())
    }

    #[inline(always)]
    fn torque(
        &self,
        _pair: &(),
        _normal: &NormalResponse,
        _kinematics: &Kinematics,
        _history: &mut (),
    ) -> RollingTorque {
        RollingTorque::default()
    }

    #[inline(always)]
    fn torque_lanes<A: LaneArch>(
        &self,
        _pairs: [&(); LANES],
        _normal: &NormalResponses<A>,
        kinematics: &KinematicsLanes<A>,
        _histories: &mut [(); LANES],
    ) -> RollingTorques<A> {
        RollingTorques::zeros(kinematics.arch())
    }
}

/// The constant directional torque model, EDEM's "Standard Rolling Friction": the lever is the
/// distance from the contact point to the particle's centre of mass (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ConstantDirectionalTorque;

/// The constant directional torque with the touching sphere's radius as the lever (this
/// project's engine revisions ≤ 7; not EDEM's model for clumps, kept to reproduce old results).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ConstantDirectionalTorqueSphereLever;

/// `ω / |ω|`, or zero for a body that does not turn.
#[inline(always)]
fn unit_or_zero(vector: &Vector3<f64>) -> Vector3<f64> {
    let length = vector.norm();
    if length > 0.0 { vector / length } else { Vector3::zeros() }
}

/// `τᵢ = −μr Fn⁺ Lᵢ ω̂ᵢ`, `τⱼ = −μr Fn⁺ Lⱼ ω̂ⱼ` (none on a wall) for levers `(Lᵢ, Lⱼ)`.
#[inline(always)]
fn cdt_torque(
    rolling_friction: f64,
    normal: &NormalResponse,
    kinematics: &Kinematics,
    (lever_i, lever_j): (f64, f64),
) -> RollingTorque {
    let magnitude = rolling_friction * normal.compressive_force();
    let torque_j = if kinematics.bodies.radius_j.is_finite() {
        -unit_or_zero(&kinematics.angular_velocity_j) * (magnitude * lever_j)
    } else {
        Vector3::zeros()
    };
    RollingTorque {
        torque_i: -unit_or_zero(&kinematics.angular_velocity_i) * (magnitude * lever_i),
        torque_j,
    }
}

/// [`cdt_torque`] lane by lane.
#[inline(always)]
fn cdt_torque_lanes<A: LaneArch>(
    rolling_frictions: [&f64; LANES],
    normal: &NormalResponses<A>,
    kinematics: &KinematicsLanes<A>,
    (lever_i, lever_j): (Lanes<A>, Lanes<A>),
) -> RollingTorques<A> {
    let arch = kinematics.arch();
    let rolling_friction = Lanes::from_fn(arch, |k| *rolling_frictions[k]);
    let magnitude = rolling_friction * normal.compressive_force();
    let torque_j = kinematics.bodies.radius_j.is_finite().select3(
        (-unit_or_zero_lanes(&kinematics.angular_velocity_j)).scale(magnitude * lever_j),
        Vector3s::zeros(arch),
    );
    RollingTorques {
        torque_i: (-unit_or_zero_lanes(&kinematics.angular_velocity_i)).scale(magnitude * lever_i),
        torque_j,
    }
}

/// [`Kinematics::body_levers`] lane by lane: `|o + a n|`, or `a` itself where `|o|² = 0`.
#[inline(always)]
fn body_levers_lanes<A: LaneArch>(kinematics: &KinematicsLanes<A>) -> (Lanes<A>, Lanes<A>) {
    let (arm_i, arm_j) = kinematics.bodies.lever_arms(kinematics.overlap);
    let lever_i = lever_lanes(&kinematics.centre_offset_i, kinematics.normal.scale(arm_i), arm_i);
    // Against a wall `a_j` is infinite; the torque on j is dropped there, whatever this holds.
    let lever_j =
        lever_lanes(&kinematics.centre_offset_j, (-kinematics.normal).scale(arm_j), arm_j);
    (lever_i, lever_j)
}

/// One side of [`body_levers_lanes`]: `|o + a n|` where `|o|² > 0`, `length` elsewhere. A function
/// that is always inlined, not a closure: a closure that the compiler keeps out of line does not
/// run with the caller's AVX target features, so every lane operation in it became a call
/// (16 % of a clump pour's time in `cargo xtask run`, perf, session 23).
#[inline(always)]
fn lever_lanes<A: LaneArch>(offset: &Vector3s<A>, arm: Vector3s<A>, length: Lanes<A>) -> Lanes<A> {
    let zero = length.splat_like(0.0);
    offset.norm_squared().gt(zero).select((*offset + arm).norm_squared().sqrt(), length)
}

impl RollingModel for ConstantDirectionalTorque {
    type Pair = f64;
    type History = ();
    const NAME: &'static str = "cdt";
    const USES_BODY_LEVER: bool = true;

    fn describe(&self) -> String {
        "cdt (EDEM Standard Rolling Friction: τ = −μr Fn⁺ |r_contact − r_COM| ω̂_body, lever \
         body, a pure torque on each body)"
            .to_owned()
    }

    fn pair(&self, coefficients: &PairCoefficients) -> Result<f64, ParamError> {
        require_non_negative("rolling_friction", coefficients.rolling_friction)
    }

    #[inline(always)]
    fn torque(
        &self,
        rolling_friction: &f64,
        normal: &NormalResponse,
        kinematics: &Kinematics,
        _history: &mut (),
    ) -> RollingTorque {
        cdt_torque(*rolling_friction, normal, kinematics, kinematics.body_levers())
    }

    #[inline(always)]
    fn torque_lanes<A: LaneArch>(
        &self,
        rolling_frictions: [&f64; LANES],
        normal: &NormalResponses<A>,
        kinematics: &KinematicsLanes<A>,
        _histories: &mut [(); LANES],
    ) -> RollingTorques<A> {
        cdt_torque_lanes(rolling_frictions, normal, kinematics, body_levers_lanes(kinematics))
    }
}

impl RollingModel for ConstantDirectionalTorqueSphereLever {
    type Pair = f64;
    type History = ();
    const NAME: &'static str = "cdt";

    fn describe(&self) -> String {
        "cdt (constant directional torque τ = −μr Fn⁺ R_sphere ω̂_body, lever sphere: engine \
         revisions ≤ 7, not EDEM's lever for clumps)"
            .to_owned()
    }

    fn pair(&self, coefficients: &PairCoefficients) -> Result<f64, ParamError> {
        require_non_negative("rolling_friction", coefficients.rolling_friction)
    }

    #[inline(always)]
    fn torque(
        &self,
        rolling_friction: &f64,
        normal: &NormalResponse,
        kinematics: &Kinematics,
        _history: &mut (),
    ) -> RollingTorque {
        let bodies = &kinematics.bodies;
        cdt_torque(*rolling_friction, normal, kinematics, (bodies.radius_i, bodies.radius_j))
    }

    #[inline(always)]
    fn torque_lanes<A: LaneArch>(
        &self,
        rolling_frictions: [&f64; LANES],
        normal: &NormalResponses<A>,
        kinematics: &KinematicsLanes<A>,
        _histories: &mut [(); LANES],
    ) -> RollingTorques<A> {
        let bodies = &kinematics.bodies;
        cdt_torque_lanes(rolling_frictions, normal, kinematics, (bodies.radius_i, bodies.radius_j))
    }
}

/// [`unit_or_zero`] lane by lane.
#[inline(always)]
fn unit_or_zero_lanes<A: LaneArch>(vector: &Vector3s<A>) -> Vector3s<A> {
    let length = vector.norm_squared().sqrt();
    length.gt(length.splat_like(0.0)).select3(vector.divide(length), Vector3s::zeros(vector.arch()))
}

/// The elastic–plastic spring–dashpot rolling model of Ai et al. (2011), LIGGGHTS `epsd`, with
/// viscous damping ratio `η_r` (see the module docs for where it differs from LIGGGHTS).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Epsd {
    viscous_damping: f64,
}

impl Default for Epsd {
    /// `η_r = 0.3`, the value Ai et al. (2011) recommend.
    fn default() -> Self {
        Self { viscous_damping: 0.3 }
    }
}

impl Epsd {
    /// The stiffness prefactor of Ai et al. (2011) for 3-D, as in LIGGGHTS `epsd`.
    pub const STIFFNESS_PREFACTOR: f64 = 2.25;

    /// An EPSD model with viscous damping ratio `η_r ≥ 0` (LIGGGHTS'
    /// `coefficientRollingViscousDamping`; with 0 it is still `epsd`'s stiffness, not `epsd2`).
    ///
    /// # Errors
    /// [`ParamError::OutOfRange`] naming `rolling_viscous_damping`.
    pub fn new(viscous_damping: f64) -> Result<Self, ParamError> {
        require_non_negative("rolling_viscous_damping", viscous_damping)?;
        Ok(Self { viscous_damping })
    }

    /// The viscous damping ratio `η_r`.
    pub fn viscous_damping(&self) -> f64 {
        self.viscous_damping
    }
}

/// The rolling spring of one contact.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct RollingSpring {
    /// Spring torque on body *i* (N m).
    pub torque: Vector3<f64>,
}

impl RollingModel for Epsd {
    type Pair = f64;
    type History = RollingSpring;
    const NAME: &'static str = "epsd";

    fn describe(&self) -> String {
        format!(
            "epsd (Ai et al. 2011 / LIGGGHTS epsd / EDEM Type C: k_r = 2.25 k_n μr² R*², η_r = {}, \
             spring and total capped at μr R* Fn⁺, spring turned into the tangent plane)",
            self.viscous_damping
        )
    }

    fn pair(&self, coefficients: &PairCoefficients) -> Result<f64, ParamError> {
        require_non_negative("rolling_friction", coefficients.rolling_friction)
    }

    #[inline(always)]
    fn torque(
        &self,
        rolling_friction: &f64,
        normal: &NormalResponse,
        kinematics: &Kinematics,
        history: &mut RollingSpring,
    ) -> RollingTorque {
        let bodies = &kinematics.bodies;
        let normal_direction = &kinematics.normal;
        let relative_spin = kinematics.angular_velocity_i - kinematics.angular_velocity_j;
        let rolling_rate = relative_spin - normal_direction * relative_spin.dot(normal_direction);
        let effective_radius = bodies.effective_radius();
        let stiffness = Self::STIFFNESS_PREFACTOR
            * normal.stiffness
            * rolling_friction
            * rolling_friction
            * effective_radius
            * effective_radius;
        let spring = rotate_into_plane(history.torque, normal_direction)
            - rolling_rate * (stiffness * kinematics.dt);
        let cap = rolling_friction * effective_radius * normal.compressive_force();
        let spring_squared = spring.norm_squared();
        let total = if spring_squared > cap * cap {
            history.torque = spring * (cap / spring_squared.sqrt());
            history.torque
        } else if self.viscous_damping == 0.0 {
            // No dashpot: the spring is the torque (and is within the cap).
            history.torque = spring;
            spring
        } else {
            history.torque = spring;
            let inverse_inertia = 1.0 / (1.4 * bodies.mass_i * bodies.radius_i * bodies.radius_i)
                + 1.0 / (1.4 * bodies.mass_j * bodies.radius_j * bodies.radius_j);
            let damping = self.viscous_damping * 2.0 * (stiffness / inverse_inertia).sqrt();
            let total = spring - rolling_rate * damping;
            // The dashpot may not lift the torque above full mobilisation either: when the
            // normal force rises, the spring drops below the cap while the sphere still rolls
            // fast, and an uncapped dashpot would then brake it far harder than μr R* Fn.
            let total_squared = total.norm_squared();
            if total_squared > cap * cap { total * (cap / total_squared.sqrt()) } else { total }
        };
        RollingTorque { torque_i: total, torque_j: -total }
    }

    #[inline(always)]
    fn torque_lanes<A: LaneArch>(
        &self,
        rolling_frictions: [&f64; LANES],
        normal: &NormalResponses<A>,
        kinematics: &KinematicsLanes<A>,
        histories: &mut [RollingSpring; LANES],
    ) -> RollingTorques<A> {
        let arch = kinematics.arch();
        let rolling_friction = Lanes::from_fn(arch, |k| *rolling_frictions[k]);
        let bodies = &kinematics.bodies;
        let normal_direction = &kinematics.normal;
        let relative_spin = kinematics.angular_velocity_i - kinematics.angular_velocity_j;
        let rolling_rate =
            relative_spin - normal_direction.scale(relative_spin.dot(normal_direction));
        let effective_radius = bodies.effective_radius();
        let stiffness = Self::STIFFNESS_PREFACTOR
            * normal.stiffness
            * rolling_friction
            * rolling_friction
            * effective_radius
            * effective_radius;
        let history = Vector3s::from_fn(arch, |k| histories[k].torque);
        let spring = lanes::rotate_into_plane(history, normal_direction)
            - rolling_rate.scale(stiffness * kinematics.dt);
        let cap = rolling_friction * effective_radius * normal.compressive_force();
        let spring_squared = spring.norm_squared();
        let slipping = spring_squared.gt(cap * cap);
        let capped = spring.scale(cap / spring_squared.sqrt());
        let kept = slipping.select3(capped, spring);
        for (history, torque) in histories.iter_mut().zip(kept.to_array()) {
            history.torque = torque;
        }
        let total = if self.viscous_damping == 0.0 {
            kept
        } else {
            let inverse_inertia = 1.0 / (1.4 * bodies.mass_i * bodies.radius_i * bodies.radius_i)
                + 1.0 / (1.4 * bodies.mass_j * bodies.radius_j * bodies.radius_j);
            let damping = self.viscous_damping * 2.0 * (stiffness / inverse_inertia).sqrt();
            let damped = spring - rolling_rate.scale(damping);
            let damped_squared = damped.norm_squared();
            let over = damped_squared.gt(cap * cap);
            let damped = over.select3(damped.scale(cap / damped_squared.sqrt()), damped);
            slipping.select3(capped, damped)
        };
        RollingTorques { torque_i: total, torque_j: -total }
    }

    fn swap_history(history: &mut RollingSpring) {
        history.torque = -history.torque;
    }
}

/// LIGGGHTS' `epsd2` rolling model: `k_r = k_t R*²`, no dashpot, `|M| ≤ μr R* |Fn|`, the spring
/// kept as stored (see the module docs; LIGGGHTS-PUBLIC `src/rolling_model_epsd2.h`).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Epsd2;

impl RollingModel for Epsd2 {
    type Pair = f64;
    type History = RollingSpring;
    const NAME: &'static str = "epsd2";

    fn describe(&self) -> String {
        "epsd2 (LIGGGHTS rolling_model_epsd2.h: k_r = k_t R*², no dashpot, spring capped at \
         μr R* |Fn|, not turned into the tangent plane)"
            .to_owned()
    }

    fn pair(&self, coefficients: &PairCoefficients) -> Result<f64, ParamError> {
        require_non_negative("rolling_friction", coefficients.rolling_friction)
    }

    #[inline(always)]
    fn torque(
        &self,
        rolling_friction: &f64,
        normal: &NormalResponse,
        kinematics: &Kinematics,
        history: &mut RollingSpring,
    ) -> RollingTorque {
        let normal_direction = &kinematics.normal;
        let relative_spin = kinematics.angular_velocity_i - kinematics.angular_velocity_j;
        let rolling_rate = relative_spin - normal_direction * relative_spin.dot(normal_direction);
        let effective_radius = kinematics.bodies.effective_radius();
        let stiffness = normal.tangential_stiffness * effective_radius * effective_radius;
        let spring = history.torque - rolling_rate * (stiffness * kinematics.dt);
        let cap = rolling_friction * effective_radius * normal.force.abs();
        let spring_squared = spring.norm_squared();
        let torque = if spring_squared > cap * cap {
            spring * (cap / spring_squared.sqrt())
        } else {
            spring
        };
        history.torque = torque;
        RollingTorque { torque_i: torque, torque_j: -torque }
    }

    #[inline(always)]
    fn torque_lanes<A: LaneArch>(
        &self,
        rolling_frictions: [&f64; LANES],
        normal: &NormalResponses<A>,
        kinematics: &KinematicsLanes<A>,
        histories: &mut [RollingSpring; LANES],
    ) -> RollingTorques<A> {
        let arch = kinematics.arch();
        let rolling_friction = Lanes::from_fn(arch, |k| *rolling_frictions[k]);
        let normal_direction = &kinematics.normal;
        let relative_spin = kinematics.angular_velocity_i - kinematics.angular_velocity_j;
        let rolling_rate =
            relative_spin - normal_direction.scale(relative_spin.dot(normal_direction));
        let effective_radius = kinematics.bodies.effective_radius();
        let stiffness = normal.tangential_stiffness * effective_radius * effective_radius;
        let history = Vector3s::from_fn(arch, |k| histories[k].torque);
        let spring = history - rolling_rate.scale(stiffness * kinematics.dt);
        let cap = rolling_friction * effective_radius * normal.force.abs();
        let spring_squared = spring.norm_squared();
        let torque =
            spring_squared.gt(cap * cap).select3(spring.scale(cap / spring_squared.sqrt()), spring);
        for (history, value) in histories.iter_mut().zip(torque.to_array()) {
            history.torque = value;
        }
        RollingTorques { torque_i: torque, torque_j: -torque }
    }

    fn swap_history(history: &mut RollingSpring) {
        history.torque = -history.torque;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{BodyPair, lever_arms};

    fn response(force: f64, stiffness: f64, tangential_stiffness: f64) -> NormalResponse {
        NormalResponse { force, stiffness, tangential_stiffness, tangential_damping: 0.0 }
    }

    fn contact(bodies: BodyPair, overlap: f64, spin_i: Vector3<f64>) -> Kinematics {
        Kinematics {
            normal: Vector3::new(0.0, 0.0, -1.0),
            overlap,
            bodies,
            relative_velocity: Vector3::zeros(),
            angular_velocity_i: spin_i,
            angular_velocity_j: Vector3::zeros(),
            dt: 1e-6,
            centre_offset_i: Vector3::zeros(),
            centre_offset_j: Vector3::zeros(),
        }
    }

    /// A single sphere's body lever is its lever arm `R − δ R*/R` itself, to the bit: the torque
    /// is the constant directional torque evaluated with that arm.
    #[test]
    fn a_single_spheres_cdt_lever_is_its_lever_arm_to_the_bit() {
        for bodies in [
            BodyPair::against_wall(0.0025, 6.5e-5),
            BodyPair { radius_i: 0.002, radius_j: 0.003, mass_i: 3e-5, mass_j: 9e-5 },
        ] {
            let overlap = 3.7e-6;
            let k = contact(bodies, overlap, Vector3::new(0.3, -2.0, 0.1));
            let normal = response(0.8, 2.0e4, 1.5e4);
            let arms = lever_arms(&bodies, overlap);
            let expected = cdt_torque(0.23, &normal, &k, arms);
            let body = ConstantDirectionalTorque.torque(&0.23, &normal, &k, &mut ());
            assert_eq!(format!("{body:?}"), format!("{expected:?}"));
            // The old lever is the radius, which differs by the overlap's share.
            let sphere = ConstantDirectionalTorqueSphereLever.torque(&0.23, &normal, &k, &mut ());
            let ratio = body.torque_i.norm() / sphere.torque_i.norm();
            assert!((ratio - arms.0 / bodies.radius_i).abs() < 1e-15, "{ratio}");
        }
    }

    /// A clump sphere 2 mm from its body's centre along x, its body tilted so that the contact
    /// point with a plane below lies at `o + a n`: the lever is `|o + a n|`, worked out by hand.
    #[test]
    fn a_clump_spheres_cdt_lever_is_the_contact_points_distance_from_the_centre_of_mass() {
        let (radius, overlap, theta) = (0.001, 2e-6, 30f64.to_radians());
        let bodies = BodyPair::against_wall(radius, 1e-5);
        let mut k = contact(bodies, overlap, Vector3::new(0.0, 4.0, 0.0));
        k.centre_offset_i = Vector3::new(0.002 * theta.cos(), 0.0, -0.002 * theta.sin());
        let arm = radius - overlap;
        let by_hand = ((0.002 * theta.cos()).powi(2) + (0.002 * theta.sin() + arm).powi(2)).sqrt();
        let (mu, force) = (0.3, 0.05);
        let torque = ConstantDirectionalTorque.torque(&mu, &response(force, 1e4, 1e4), &k, &mut ());
        let expected = Vector3::new(0.0, -mu * force * by_hand, 0.0);
        assert!((torque.torque_i - expected).norm() <= 1e-15 * expected.norm(), "{torque:?}");
        assert_eq!(torque.torque_j, Vector3::zeros());
    }

    /// `epsd2` step by step against LIGGGHTS' `calcRollTorque` (rolling_model_epsd2.h) written
    /// out here in LIGGGHTS' own sign convention: `M_L = M_L,old + k_t R*² ω_t Δt`, capped at
    /// `μr R* |Fn|`, body *i* receiving `−M_L`. Our history is body *i*'s torque, `−M_L`.
    #[test]
    fn epsd2_follows_liggghts_calc_roll_torque() {
        let bodies =
            BodyPair { radius_i: 0.0025, radius_j: 0.0025, mass_i: 6.5e-5, mass_j: 6.5e-5 };
        let reff = bodies.effective_radius();
        let mu = 0.2;
        let mut history = RollingSpring::default();
        let mut liggghts = Vector3::zeros();
        // Spin that rises and turns, a normal force that falls through zero and pulls.
        for step in 0..400 {
            let t = step as f64 * 1e-5;
            let normal_direction = Vector3::new(0.1 * t.sin(), 0.0, 1.0).normalize();
            let spin_i = Vector3::new(3.0 * (50.0 * t).cos(), 2.0, 0.5 + 0.2 * t);
            let spin_j = Vector3::new(0.0, -1.0, 0.3);
            let force = 0.4 - 400.0 * t;
            let kt = 2.0e3 + 10.0 * step as f64;
            let mut k = contact(bodies, 1e-6, spin_i);
            k.normal = normal_direction;
            k.angular_velocity_j = spin_j;
            k.dt = 1e-5;
            let ours = Epsd2.torque(&mu, &response(force, 5e3, kt), &k, &mut history);
            let wr = spin_i - spin_j;
            let wr_t = wr - normal_direction * wr.dot(&normal_direction);
            let mut torque = liggghts + wr_t * (1e-5 * kt * reff * reff);
            let max = force.abs() * reff * mu;
            if torque.norm() > max {
                torque *= max / torque.norm();
            }
            liggghts = torque;
            let tolerance = 1e-12 * max.max(1e-12);
            assert!((ours.torque_i + liggghts).norm() <= tolerance, "step {step}");
            assert!((ours.torque_j - liggghts).norm() <= tolerance, "step {step}");
            assert!((history.torque + liggghts).norm() <= tolerance, "step {step}");
        }
    }

    /// `epsd` has Ai's stiffness `2.25 k_n μr² R*²`, `epsd2` LIGGGHTS' `k_t R*²`: one elastic step
    /// from rest gives `k_r ω Δt` each.
    #[test]
    fn the_two_spring_models_have_their_references_stiffnesses() {
        let bodies = BodyPair::against_wall(0.002, 3e-5);
        let k = contact(bodies, 1e-6, Vector3::new(1e-3, 0.0, 0.0));
        let (kn, kt, mu) = (3.0e4, 2.0e4, 0.25);
        let normal = response(10.0, kn, kt);
        let epsd2 = Epsd2.torque(&mu, &normal, &k, &mut RollingSpring::default());
        let epsd = Epsd::new(0.0).unwrap().torque(&mu, &normal, &k, &mut RollingSpring::default());
        let (r, spin_dt) = (0.002, 1e-3 * 1e-6);
        assert!((epsd2.torque_i.x + kt * r * r * spin_dt).abs() < 1e-25);
        assert!((epsd.torque_i.x + 2.25 * kn * mu * mu * r * r * spin_dt).abs() < 1e-25);
    }
}

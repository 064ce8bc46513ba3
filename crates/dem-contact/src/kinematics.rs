//! The data that crosses the seam between the engine and a contact law.

use nalgebra::Vector3;

/// The two bodies of a contact, as the law needs to know them.
///
/// For a clump the mass is the whole clump's mass and the radius that of the touching sphere.
/// A wall is body *j* with `radius_j = f64::INFINITY` and `mass_j = f64::INFINITY`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyPair {
    /// Radius of the touching sphere of body *i* (m).
    pub radius_i: f64,
    /// Radius of the touching sphere of body *j* (m); infinite for a wall.
    pub radius_j: f64,
    /// Mass of body *i* (kg).
    pub mass_i: f64,
    /// Mass of body *j* (kg); infinite for a wall.
    pub mass_j: f64,
}

impl BodyPair {
    /// A sphere (or clump sphere) against a fixed wall.
    pub fn against_wall(radius: f64, mass: f64) -> Self {
        Self { radius_i: radius, radius_j: f64::INFINITY, mass_i: mass, mass_j: f64::INFINITY }
    }

    /// Whether body *j* is a wall (infinite radius or mass, as [`Self::against_wall`] builds).
    pub fn j_is_wall(&self) -> bool {
        self.radius_j.is_infinite() || self.mass_j.is_infinite()
    }

    /// Effective radius `R* = (1/Ri + 1/Rj)^-1` (m); `Ri` for a wall.
    #[inline(always)]
    pub fn effective_radius(&self) -> f64 {
        1.0 / (1.0 / self.radius_i + 1.0 / self.radius_j)
    }

    /// Effective mass `m* = (1/mi + 1/mj)^-1` (kg); `mi` for a wall.
    #[inline(always)]
    pub fn effective_mass(&self) -> f64 {
        1.0 / (1.0 / self.mass_i + 1.0 / self.mass_j)
    }

    /// The same pair seen from body *j*.
    pub fn swapped(&self) -> Self {
        Self {
            radius_i: self.radius_j,
            radius_j: self.radius_i,
            mass_i: self.mass_j,
            mass_j: self.mass_i,
        }
    }
}

/// The kinematics of one contact at one time step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kinematics {
    /// Unit normal from the centre of sphere *i* towards sphere *j* (towards the wall).
    pub normal: Vector3<f64>,
    /// Overlap `δ = Ri + Rj − distance` (m); negative when apart.
    pub overlap: f64,
    /// The two bodies.
    pub bodies: BodyPair,
    /// Velocity of body *i*'s contact point minus body *j*'s (m/s), rotation included.
    pub relative_velocity: Vector3<f64>,
    /// Angular velocity of body *i* (rad/s).
    pub angular_velocity_i: Vector3<f64>,
    /// Angular velocity of body *j* (rad/s); zero for a fixed wall.
    pub angular_velocity_j: Vector3<f64>,
    /// The time step (s), for laws that integrate springs.
    pub dt: f64,
    /// Vector from body *i*'s centre of mass to the centre of its touching sphere (m): zero for a
    /// single sphere. Read by rolling models whose lever is the particle's
    /// ([`ContactLaw::USES_BODY_LEVER`](crate::ContactLaw::USES_BODY_LEVER), EDEM's standard
    /// rolling friction); the engine fills it for those laws only and leaves it zero otherwise.
    pub centre_offset_i: Vector3<f64>,
    /// As [`Self::centre_offset_i`] for body *j* (zero for a wall).
    pub centre_offset_j: Vector3<f64>,
}

/// What a law returns for one contact.
///
/// Torques are about the centres of the touching spheres; the engine moves them to a clump's
/// centre of mass itself.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ContactForce {
    /// Force on body *i* (N); body *j* receives `-force`.
    pub force: Vector3<f64>,
    /// Torque on sphere *i* about its centre (N m).
    pub torque_i: Vector3<f64>,
    /// Torque on sphere *j* about its centre (N m).
    pub torque_j: Vector3<f64>,
}

impl ContactForce {
    /// No interaction.
    pub const ZERO: Self = Self {
        force: Vector3::new(0.0, 0.0, 0.0),
        torque_i: Vector3::new(0.0, 0.0, 0.0),
        torque_j: Vector3::new(0.0, 0.0, 0.0),
    };
}

/// The distances from the two centres to the contact point (m), `(a_i, a_j)`.
///
/// The contact point splits the overlap in proportion to curvature: `a_i = Ri − δ R*/Ri`,
/// `a_j = Rj − δ R*/Rj` (equal spheres: each `R − δ/2`; a wall: `a_i = Ri − δ`, the distance to
/// the wall plane). Because `a_i + a_j` is the centre distance, the tangential force produces no
/// net angular momentum: the torques and the force couple balance exactly. `a_j` is infinite
/// for a wall; laws return a zero torque on a wall.
#[inline(always)]
pub fn lever_arms(bodies: &BodyPair, overlap: f64) -> (f64, f64) {
    let effective_radius = bodies.effective_radius();
    let lever_i = bodies.radius_i - overlap * effective_radius / bodies.radius_i;
    let lever_j = if bodies.radius_j.is_finite() {
        bodies.radius_j - overlap * effective_radius / bodies.radius_j
    } else {
        f64::INFINITY
    };
    (lever_i, lever_j)
}

/// Position, velocity and angular velocity of one body, for [`Kinematics::between`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyMotion {
    /// Centre of the touching sphere (m).
    pub centre: Vector3<f64>,
    /// Velocity of that centre (m/s).
    pub velocity: Vector3<f64>,
    /// Angular velocity (rad/s).
    pub angular_velocity: Vector3<f64>,
}

impl Kinematics {
    /// The kinematics of two spheres from their motions, with the contact-point velocities
    /// taken at the [`lever_arms`] the laws use for torques (so work and torque agree).
    ///
    /// Returns `None` when the centres coincide (no normal is defined).
    pub fn between(
        bodies: BodyPair,
        motion_i: &BodyMotion,
        motion_j: &BodyMotion,
        dt: f64,
    ) -> Option<Self> {
        let offset = motion_j.centre - motion_i.centre;
        let distance = offset.norm();
        if distance.is_nan() || distance <= 0.0 {
            return None;
        }
        let normal = offset / distance;
        let overlap = bodies.radius_i + bodies.radius_j - distance;
        let (lever_i, lever_j) = lever_arms(&bodies, overlap);
        let contact_velocity_i =
            motion_i.velocity + motion_i.angular_velocity.cross(&(normal * lever_i));
        let contact_velocity_j =
            motion_j.velocity + motion_j.angular_velocity.cross(&(-normal * lever_j));
        Some(Self {
            normal,
            overlap,
            bodies,
            relative_velocity: contact_velocity_i - contact_velocity_j,
            angular_velocity_i: motion_i.angular_velocity,
            angular_velocity_j: motion_j.angular_velocity,
            dt,
            centre_offset_i: Vector3::zeros(),
            centre_offset_j: Vector3::zeros(),
        })
    }

    /// The same contact between clumps whose touching spheres lie `offset_i` and `offset_j` from
    /// their bodies' centres of mass (see [`Self::centre_offset_i`]).
    pub fn with_centre_offsets(self, offset_i: Vector3<f64>, offset_j: Vector3<f64>) -> Self {
        Self { centre_offset_i: offset_i, centre_offset_j: offset_j, ..self }
    }

    /// The distances from the contact point to the centres of mass of body *i* and body *j*
    /// (m), `|oᵢ + aᵢ n|` and `|oⱼ − aⱼ n|` with the [`lever_arms`] `aᵢ, aⱼ` and the
    /// [`centre offsets`](Self::centre_offset_i) `oᵢ, oⱼ`. A body whose offset is zero (a single
    /// sphere) gets its lever arm itself, `aᵢ = Rᵢ − δ R*/Rᵢ`, to the bit; body *j*'s distance
    /// is infinite for a wall.
    #[inline(always)]
    pub fn body_levers(&self) -> (f64, f64) {
        let (arm_i, arm_j) = lever_arms(&self.bodies, self.overlap);
        // A zero offset (`|o|² = 0`, the lanes' test too) takes the arm's length as it is.
        let distance = |offset: &Vector3<f64>, arm: Vector3<f64>, length: f64| {
            if offset.norm_squared() > 0.0 { (offset + arm).norm() } else { length }
        };
        let lever_i = distance(&self.centre_offset_i, self.normal * arm_i, arm_i);
        let lever_j = if arm_j.is_finite() {
            distance(&self.centre_offset_j, -self.normal * arm_j, arm_j)
        } else {
            f64::INFINITY
        };
        (lever_i, lever_j)
    }

    /// The kinematics of a sphere against a fixed plane through `point_on_wall` with unit
    /// outward normal `wall_normal` (pointing towards the sphere's side).
    pub fn against_wall(
        radius: f64,
        mass: f64,
        motion: &BodyMotion,
        point_on_wall: Vector3<f64>,
        wall_normal: Vector3<f64>,
        dt: f64,
    ) -> Self {
        let height = (motion.centre - point_on_wall).dot(&wall_normal);
        let normal = -wall_normal;
        let overlap = radius - height;
        let bodies = BodyPair::against_wall(radius, mass);
        let (lever_i, _) = lever_arms(&bodies, overlap);
        Self {
            normal,
            overlap,
            bodies,
            relative_velocity: motion.velocity + motion.angular_velocity.cross(&(normal * lever_i)),
            angular_velocity_i: motion.angular_velocity,
            angular_velocity_j: Vector3::zeros(),
            dt,
            centre_offset_i: Vector3::zeros(),
            centre_offset_j: Vector3::zeros(),
        }
    }

    /// The same contact seen from body *j* (normal, relative velocity and bodies turned round).
    pub fn swapped(&self) -> Self {
        Self {
            normal: -self.normal,
            overlap: self.overlap,
            bodies: self.bodies.swapped(),
            relative_velocity: -self.relative_velocity,
            angular_velocity_i: self.angular_velocity_j,
            angular_velocity_j: self.angular_velocity_i,
            dt: self.dt,
            centre_offset_i: self.centre_offset_j,
            centre_offset_j: self.centre_offset_i,
        }
    }

    /// Approach speed `v · n` (m/s): positive while the bodies approach.
    #[inline(always)]
    pub fn approach_speed(&self) -> f64 {
        self.relative_velocity.dot(&self.normal)
    }

    /// Tangential part of the relative contact-point velocity (m/s).
    #[inline(always)]
    pub fn tangential_velocity(&self) -> Vector3<f64> {
        self.relative_velocity - self.normal * self.approach_speed()
    }
}

impl ContactForce {
    /// The same result seen from body *j*: force negated, torques exchanged.
    pub fn swapped(&self) -> Self {
        Self { force: -self.force, torque_i: self.torque_j, torque_j: self.torque_i }
    }

    /// Compressive normal force `−F · n` (N) on body *i* for normal `n`; negative if it pulls.
    #[inline(always)]
    pub fn normal_component(&self, normal: &Vector3<f64>) -> f64 {
        -self.force.dot(normal)
    }
}

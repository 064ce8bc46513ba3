//! What a world tells its callers: the state hash, energies and momenta, counts, timings and
//! settings, and read-only views of its bodies and spheres.

use dem_contact::ContactLaw;
use nalgebra::{UnitQuaternion, Vector3};

use super::state::{
    BodyDynamics, BodyId, BodyLoad, BodyStatic, PhaseTimings, WorldConfig, body_energy,
};
use super::{World, WorldWall};
use crate::template::ParticleTemplate;

impl<L: ContactLaw> World<L> {
    /// A hash of the bits of every body's position, velocity and angular momentum, in body
    /// order: equal for two worlds in the same state bit for bit, and almost surely different
    /// when any of those bits differ. The orientation is not hashed, as in the hashes that
    /// VALIDATION records, which this keeps comparable: a clump whose orientation alone differs
    /// shows in the others a step later. For comparing runs of one build (one thread against
    /// two, a resumed run against an uninterrupted one); the hasher is the standard library's,
    /// which may change between Rust releases, so a hash is not a record to keep across
    /// toolchains.
    pub fn state_hash(&self) -> u64 {
        use std::hash::{Hash, Hasher};
        let mut hasher = std::collections::hash_map::DefaultHasher::new();
        for d in &self.dynamics {
            for v in [d.position, d.velocity, d.angular_momentum] {
                for x in v.iter() {
                    x.to_bits().hash(&mut hasher);
                }
            }
        }
        hasher.finish()
    }

    /// Kinetic energy, translational plus rotational (J), summed in body order.
    pub fn kinetic_energy(&self) -> f64 {
        self.bodies.iter().zip(&self.dynamics).map(|(b, d)| d.kinetic_energy(b)).sum()
    }

    /// Kinetic plus gravitational potential energy `−m g·x` (J).
    pub fn mechanical_energy(&self) -> f64 {
        self.bodies
            .iter()
            .zip(&self.dynamics)
            .map(|(b, d)| body_energy(b, d, &self.config.gravity))
            .sum()
    }

    /// Total linear momentum (kg m/s).
    pub fn linear_momentum(&self) -> Vector3<f64> {
        self.bodies.iter().zip(&self.dynamics).map(|(b, d)| d.velocity * b.mass).sum()
    }

    /// Total angular momentum about the origin (kg m²/s).
    pub fn angular_momentum(&self) -> Vector3<f64> {
        self.bodies
            .iter()
            .zip(&self.dynamics)
            .map(|(b, d)| d.position.cross(&(d.velocity * b.mass)) + d.angular_momentum)
            .sum()
    }

    /// Time spent per phase so far.
    pub fn timings(&self) -> PhaseTimings {
        self.timings
    }

    /// The time step in use (s).
    pub fn time_step(&self) -> f64 {
        self.dt
    }

    /// The smallest critical step of the law over the material pairs present (s).
    pub fn critical_time_step(&self) -> f64 {
        self.critical_dt
    }

    /// The material pair that sets the critical step, e.g. `stalk–steel (wall)`.
    pub fn critical_pair(&self) -> &str {
        &self.critical_pair
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Number of bodies.
    pub fn body_count(&self) -> usize {
        self.bodies.len()
    }

    /// Number of spheres.
    pub fn sphere_count(&self) -> usize {
        self.spheres.len()
    }

    /// Number of pairs in the neighbour list.
    pub fn neighbour_pairs(&self) -> usize {
        self.keys.len()
    }

    /// Number of touching contacts (pairs and sphere–wall) at the last force evaluation.
    pub fn contacts(&self) -> usize {
        self.touching
    }

    /// Number of neighbour-list rebuilds so far.
    pub fn rebuilds(&self) -> u64 {
        self.rebuilds
    }

    /// Bodies removed below the sink, and their mass (kg).
    pub fn removed(&self) -> (u64, f64) {
        (self.removed, self.removed_mass)
    }

    /// The configuration.
    pub fn config(&self) -> &WorldConfig {
        &self.config
    }

    /// The templates.
    pub fn templates(&self) -> &[ParticleTemplate] {
        &self.templates
    }

    /// The walls.
    pub fn walls(&self) -> &[WorldWall] {
        &self.walls
    }

    /// The contact law.
    pub fn law(&self) -> &L {
        &self.law
    }

    /// Material names, by index.
    pub fn material_names(&self) -> &[String] {
        &self.material_names
    }

    /// A view of body `index` (0-based, in storage order). The storage order is the order of
    /// insertion until the first neighbour-list rebuild; from then on bodies are re-ordered in
    /// space every [`WorldConfig::sort_interval`] rebuilds (use [`BodyView::id`] to follow one).
    pub fn body(&self, index: usize) -> Option<BodyView<'_>> {
        let b = self.bodies.get(index)?;
        let d = self.dynamics.get(index)?;
        Some(BodyView { static_: b, dynamics: d, load: &self.loads[index] })
    }

    /// Views of every body, in storage order.
    pub fn bodies(&self) -> impl ExactSizeIterator<Item = BodyView<'_>> + '_ {
        self.bodies.iter().zip(&self.dynamics).zip(&self.loads).map(|((b, d), l)| BodyView {
            static_: b,
            dynamics: d,
            load: l,
        })
    }

    /// Every sphere: (centre, radius, velocity, persistent body id, template index).
    pub fn spheres(&self) -> impl ExactSizeIterator<Item = SphereView> + '_ {
        self.pose.iter().zip(&self.motion).map(|(p, m)| {
            let b = &self.bodies[m.body as usize];
            SphereView {
                position: p.position,
                radius: p.radius,
                velocity: m.velocity,
                angular_velocity: m.angular_velocity,
                body_force: self.loads[m.body as usize].force,
                body_id: b.id,
                template: b.template as usize,
                material: m.material as usize,
            }
        })
    }

    /// The spheres' positions and radii, cheaply, for overlap checks (centre, radius).
    pub fn sphere_positions(&self) -> impl ExactSizeIterator<Item = (Vector3<f64>, f64)> + '_ {
        self.pose.iter().map(|k| (k.position, k.radius))
    }
}

/// A read-only view of one body.
#[derive(Clone, Copy, Debug)]
pub struct BodyView<'a> {
    static_: &'a BodyStatic,
    dynamics: &'a BodyDynamics,
    load: &'a BodyLoad,
}

impl BodyView<'_> {
    /// Persistent id.
    pub fn id(&self) -> BodyId {
        self.static_.id
    }
    /// Template index (the particle type).
    pub fn template(&self) -> usize {
        self.static_.template as usize
    }
    /// Scale factor.
    pub fn scale(&self) -> f64 {
        self.static_.scale
    }
    /// Mass (kg).
    pub fn mass(&self) -> f64 {
        self.static_.mass
    }
    /// Principal moments of inertia (kg m²).
    pub fn principal_moments(&self) -> Vector3<f64> {
        self.static_.inverse_moments.map(|x| 1.0 / x)
    }
    /// Centre of mass (m).
    pub fn position(&self) -> Vector3<f64> {
        self.dynamics.position
    }
    /// Velocity (m/s).
    pub fn velocity(&self) -> Vector3<f64> {
        self.dynamics.velocity
    }
    /// Angular velocity, world frame (rad/s).
    pub fn angular_velocity(&self) -> Vector3<f64> {
        self.dynamics.angular_velocity(self.static_)
    }
    /// Total torque of the last evaluation about the centre of mass, world frame (N m).
    pub fn torque(&self) -> Vector3<f64> {
        self.load.torque
    }

    /// Angular momentum about the centre of mass, world frame (kg m²/s).
    pub fn angular_momentum(&self) -> Vector3<f64> {
        self.dynamics.angular_momentum
    }
    /// Orientation, body → world (identity for single spheres).
    pub fn orientation(&self) -> UnitQuaternion<f64> {
        self.dynamics.orientation
    }
    /// Total force of the last evaluation, gravity included (N).
    pub fn force(&self) -> Vector3<f64> {
        self.load.force
    }
}

/// One sphere as seen from outside.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphereView {
    /// Centre (m).
    pub position: Vector3<f64>,
    /// Radius (m).
    pub radius: f64,
    /// Velocity of the centre (m/s).
    pub velocity: Vector3<f64>,
    /// Angular velocity of the sphere's body (rad/s).
    pub angular_velocity: Vector3<f64>,
    /// Total force on the sphere's body at the last evaluation, gravity included (N): a sphere's
    /// own force for a single sphere, the whole clump's for a clump's spheres.
    pub body_force: Vector3<f64>,
    /// Persistent id of the body.
    pub body_id: BodyId,
    /// Template index of the body (particle type).
    pub template: usize,
    /// Material index.
    pub material: usize,
}

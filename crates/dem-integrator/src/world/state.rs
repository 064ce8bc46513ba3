//! The settings of a world (its configuration and domain), what stops a run, and the state
//! it keeps: the per-body and per-sphere records that the passes read and write, the wall
//! contacts and the pairs' j sides, and the phase timings.

use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

#[cfg(doc)]
use super::World;
use crate::rotation::angular_velocity as omega_from;

/// Settings of a world.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldConfig {
    /// Gravitational acceleration (m/s²).
    pub gravity: Vector3<f64>,
    /// Time step (s); `None` uses `safety_factor × critical step`.
    pub time_step: Option<f64>,
    /// Fraction of the critical step that is stable (default 0.2; see the crate docs).
    pub safety_factor: f64,
    /// Verlet skin of the neighbour list (m).
    pub skin: f64,
    /// Global viscous damping rate γ (1/s): every body gets `−γ m v` and `−γ L`; 0 (off) by
    /// default, as it changes the physics of a pile.
    pub global_damping: f64,
    /// The simulation domain: a body whose centre leaves it stops the run (unless it is below
    /// `sink_below`).
    pub domain: Domain,
    /// Bodies whose centre falls below this height are removed (particles falling off a plate's
    /// free edge), counted in [`World::removed`].
    pub sink_below: Option<f64>,
    /// Steps between energy checks (0: off). NaN and domain checks run every step.
    pub energy_check_interval: u64,
    /// An energy jump is a rise of kinetic plus potential energy between two checks, beyond what
    /// insertions and moving walls brought in, of more than this fraction of the energy scale
    /// (kinetic energy plus `M |g| H`, `H` the domain height).
    pub energy_jump_fraction: f64,
    /// Neighbour-list rebuilds between spatial re-orderings of the bodies (0: never). A
    /// re-ordering puts the bodies in the Morton order of their positions, for cache locality;
    /// it changes their storage order (see [`World::body`]), never their ids.
    #[serde(default = "default_sort_interval")]
    pub sort_interval: u64,
    /// Spheres per parallel task: the bodies are cut, in storage order, into chunks that close
    /// once they hold at least this many (default 1024). The chunks depend on the bodies only,
    /// never on the number of threads, so every sum is made in the same order on any number of
    /// threads; but a different value sums in a different order (results change by round-off).
    /// A pair within one chunk has both its sides added by that chunk's force pass; one across
    /// chunks leaves its j side for the summation to gather. Larger chunks gather less (on the
    /// settled sphere deck of 16 482 spheres the summation took 0.54–0.71 s per 3000 steps with
    /// 1024 to 4096 spheres per chunk, 1.0–1.2 s with chunks of 256), smaller ones share the work
    /// better between threads.
    #[serde(default = "default_chunk_spheres")]
    pub chunk_spheres: usize,
}

fn default_sort_interval() -> u64 {
    16
}

fn default_chunk_spheres() -> usize {
    1024
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            gravity: Vector3::new(0.0, 0.0, -9.81),
            time_step: None,
            safety_factor: 0.2,
            skin: 0.001,
            global_damping: 0.0,
            domain: Domain {
                min: Vector3::new(-1.0, -1.0, -1.0),
                max: Vector3::new(1.0, 1.0, 1.0),
            },
            sink_below: None,
            energy_check_interval: 1000,
            energy_jump_fraction: 0.2,
            sort_interval: default_sort_interval(),
            chunk_spheres: default_chunk_spheres(),
        }
    }
}

/// An axis-aligned box that bodies must stay in (m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// Lower corner (m).
    pub min: Vector3<f64>,
    /// Upper corner (m).
    pub max: Vector3<f64>,
}

/// What made a run stop.
#[derive(Clone, Debug, PartialEq)]
pub enum BlowUp {
    /// A position or velocity became NaN or infinite.
    NotFinite {
        /// The body's persistent id.
        body: u64,
    },
    /// A body's centre left the domain.
    LeftDomain {
        /// The body's persistent id.
        body: u64,
        /// Where it was (m).
        position: Vector3<f64>,
    },
    /// The mechanical energy rose without a source.
    EnergyJump {
        /// Kinetic + potential energy at the previous check, plus what was brought in (J).
        before: f64,
        /// At this check (J).
        after: f64,
        /// The allowed rise (J).
        allowed: f64,
    },
}

impl std::fmt::Display for BlowUp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NotFinite { body } => {
                write!(
                    f,
                    "body {body} has a non-finite position or velocity (the time step is too large or a parameter is extreme)"
                )
            }
            Self::LeftDomain { body, position } => write!(
                f,
                "body {body} left the domain at ({:.4}, {:.4}, {:.4}) m",
                position.x, position.y, position.z
            ),
            Self::EnergyJump { before, after, allowed } => write!(
                f,
                "energy jump: kinetic + potential energy rose from {before:.6e} J to {after:.6e} J \
                 (allowed rise {allowed:.3e} J) — the integration is unstable"
            ),
        }
    }
}

/// A persistent body id (kept across removals of other bodies and across restarts).
pub type BodyId = u64;

/// Per-body data that does not change while the body exists.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct BodyStatic {
    pub id: u64,
    pub template: u32,
    pub scale: f64,
    pub mass: f64,
    /// `1 / mass`, kept so that the two half kicks of every step do not each divide (with the
    /// shallower health check, the integrate pass of the sphere benchmark went from 6.5 s to
    /// 5.4 s; VALIDATION E14); not stored in checkpoints, which set it again on loading.
    #[serde(skip)]
    pub inverse_mass: f64,
    pub inverse_moments: Vector3<f64>,
    pub first_sphere: u32,
    pub sphere_count: u32,
    pub rotates: bool,
}

/// Per-body state that the step changes: 104 bytes, all that the body pass reads and writes
/// of a body besides its spheres. The angular velocity is not stored (it follows from the
/// angular momentum and orientation, [`BodyDynamics::angular_velocity`]), nor are the forces
/// ([`BodyLoad`], which the joined pass of [`World::run`] never touches): on the sphere deck
/// the pass moved 176 bytes per body with both here (VALIDATION E14).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct BodyDynamics {
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    /// World-frame angular momentum.
    pub angular_momentum: Vector3<f64>,
    pub orientation: UnitQuaternion<f64>,
}

impl BodyDynamics {
    /// The world-frame angular velocity `R I⁻¹ Rᵀ L` (for a single sphere, whose three
    /// moments are equal, `L / I`).
    #[inline(always)]
    pub(crate) fn angular_velocity(&self, b: &BodyStatic) -> Vector3<f64> {
        if b.rotates {
            omega_from(&self.orientation, &self.angular_momentum, &b.inverse_moments)
        } else {
            self.angular_momentum * b.inverse_moments.x
        }
    }

    /// Translational plus rotational kinetic energy `½ m v² + ½ ω·L` (J).
    #[inline(always)]
    pub(crate) fn kinetic_energy(&self, b: &BodyStatic) -> f64 {
        0.5 * b.mass * self.velocity.norm_squared()
            + 0.5 * self.angular_velocity(b).dot(&self.angular_momentum)
    }
}

/// The total force (gravity and damping included) and the torque about the centre of mass of
/// a body's last force evaluation, which the next step's first half kick applies. Kept apart
/// from [`BodyDynamics`]: when [`World::run`] joins one step's second half kick with the next
/// step's first, the pass hands them over in registers and never stores them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct BodyLoad {
    pub force: Vector3<f64>,
    pub torque: Vector3<f64>,
}

/// Per-sphere data that does not change.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct SphereStatic {
    pub body: u32,
    pub offset: Vector3<f64>,
    pub has_offset: bool,
}

/// Per-sphere kinematics as checkpoints store them (the world keeps them split into
/// [`SpherePose`] and [`SphereMotion`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct SphereKin {
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub angular_velocity: Vector3<f64>,
    pub radius: f64,
    pub mass: f64,
    pub body: u32,
    pub material: u16,
}

impl SphereKin {
    pub(crate) fn join(pose: &SpherePose, motion: &SphereMotion) -> Self {
        Self {
            position: pose.position,
            velocity: motion.velocity,
            angular_velocity: motion.angular_velocity,
            radius: pose.radius,
            mass: motion.mass,
            body: motion.body,
            material: motion.material,
        }
    }

    pub(crate) fn split(&self) -> (SpherePose, SphereMotion) {
        (
            SpherePose { position: self.position, radius: self.radius },
            SphereMotion {
                velocity: self.velocity,
                angular_velocity: self.angular_velocity,
                mass: self.mass,
                body: self.body,
                material: self.material,
            },
        )
    }
}

/// Where a sphere is, recomputed from its body's pose every step: all that the distance test of
/// a listed pair reads (32 bytes, so the many listed-but-apart pairs touch little memory).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SpherePose {
    pub position: Vector3<f64>,
    pub radius: f64,
}

/// How a sphere moves, recomputed every step: what a touching contact reads besides the pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SphereMotion {
    pub velocity: Vector3<f64>,
    pub angular_velocity: Vector3<f64>,
    pub mass: f64,
    pub body: u32,
    pub material: u16,
}

/// One sphere–wall contact with its history and last force.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct WallEntry<H> {
    pub sphere: u32,
    pub wall: u16,
    pub feature: u32,
    pub history: H,
    pub force: Vector3<f64>,
    pub torque: Vector3<f64>,
}

/// Wall-clock seconds spent in each phase of the step since the world was built (not part of
/// the state: a resumed run starts from zero).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct PhaseTimings {
    /// First half kick, drift, NaN and domain checks, placing spheres from body poses, where
    /// made on their own: inside [`World::run`], most steps make these in one pass with the
    /// previous step's second half kick, counted in `sum_and_kick`.
    pub integrate: f64,
    /// Neighbour-list rebuilds.
    pub neighbours: f64,
    /// Sphere–sphere and sphere–wall forces (with the i-side sums).
    pub forces: f64,
    /// Summation onto bodies and the second half kick (and, inside [`World::run`], mostly the
    /// next step's first half kick and drift too).
    pub sum_and_kick: f64,
}

/// The j side of a pair's force: what sphere j receives is `−force` and `torque`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct JSide {
    pub force: Vector3<f64>,
    pub torque: Vector3<f64>,
}

impl JSide {
    pub const ZERO: Self =
        Self { force: Vector3::new(0.0, 0.0, 0.0), torque: Vector3::new(0.0, 0.0, 0.0) };
}

pub(super) fn body_energy(b: &BodyStatic, d: &BodyDynamics, gravity: &Vector3<f64>) -> f64 {
    d.kinetic_energy(b) - b.mass * gravity.dot(&d.position)
}

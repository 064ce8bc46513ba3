//! The world: bodies, spheres, walls, contacts and the time step (see the crate docs for the step).

use dem_contact::{
    BodyPair, BodyPairs, ContactForce, ContactLaw, Kinematics, KinematicsLanes, LANES, LaneArch,
    Lanes, Material, PairCoefficients, Vector3s,
};
use dem_geometry::{Wall, WallContact};
use nalgebra::{Point3, UnitQuaternion, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::EngineError;
use crate::neighbour::{self, GridSphere, Incidence, split_key};
use crate::rotation::{angular_velocity as omega_from, free_rotation};
use crate::template::ParticleTemplate;
use crate::wall_parts::{WallParts, find_wall_candidates};

/// Spheres per parallel task of the two per-body passes (the kicks, drift and summation): a task
/// ends at the first body that starts at or after a multiple of this ([`World::body_task_bounds`]).
/// Any split gives the same bits there, since every body is advanced on its own and the passes'
/// reductions (the largest displacement, the first bad body) do not depend on order; so these
/// tasks are smaller than the force pass's chunks, and each is a piece of its own for the
/// threads to share (`with_max_len(1)`). They are counted in spheres, not bodies, because a
/// body's cost grows with its spheres: 20 000 single spheres make 79 tasks, 3000 seven-sphere
/// clumps 83. Counted in bodies (256 each), the clumps made 12 tasks of about 50 µs each on one
/// thread, which rayon handed out several at a time; the two threads' idle times at the ends
/// of the passes then summed to 1.1–1.5 s over the clump deck's 20 000 steps, against
/// 0.22–0.33 s now (VALIDATION E16). The extra tasks cost 0.8 % more instructions on one thread
/// (callgrind).
const BODY_TASK_SPHERES: usize = 256;

/// The body bounds of chunks of at least `target` spheres ([`WorldConfig::chunk_spheres`]),
/// made greedily from the first body (only the last chunk may hold fewer): the first body of
/// each chunk, then the body count. Greedy from the start, so that appending bodies never moves
/// an existing boundary.
pub(crate) fn chunk_bounds(bodies: &[BodyStatic], target: usize) -> Vec<usize> {
    let mut bounds = vec![0];
    for k in 1..=bodies.len() {
        append_to_chunks(&mut bounds, &bodies[..k], target);
    }
    bounds
}

/// Puts the last of `bodies` into `chunks`, the chunk bounds of the others: into the last
/// chunk, or into a new one if the last holds `target` spheres already (a body's spheres are
/// contiguous, so the count is a difference of first spheres).
fn append_to_chunks(chunks: &mut Vec<usize>, bodies: &[BodyStatic], target: usize) {
    let k = bodies.len() - 1;
    let end = chunks.len() - 1;
    let full = end == 0 || {
        let start = chunks[end - 1];
        (bodies[k].first_sphere - bodies[start].first_sphere) as usize >= target
    };
    if full {
        chunks.push(k + 1);
    } else {
        chunks[end] = k + 1;
    }
}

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

/// A wall in the world: a shape, its material and its prescribed translation velocity.
#[derive(Debug)]
pub struct WorldWall {
    /// A name for reports.
    pub name: String,
    /// The shape in its initial position.
    pub shape: Box<dyn Wall>,
    /// Index of its material.
    pub material: u16,
    /// Prescribed velocity (m/s).
    pub velocity: Vector3<f64>,
    /// Displacement from the initial position (m).
    pub offset: Vector3<f64>,
    offset_at_build: Vector3<f64>,
}

impl WorldWall {
    pub(crate) fn offset_at_build(&self) -> Vector3<f64> {
        self.offset_at_build
    }

    pub(crate) fn set_offset_at_build(&mut self, offset: Vector3<f64>) {
        self.offset_at_build = offset;
    }
}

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

/// A DEM world generic over its contact law.
pub struct World<L: ContactLaw> {
    pub(crate) law: L,
    pub(crate) config: WorldConfig,
    pub(crate) dt: f64,
    pub(crate) critical_dt: f64,
    pub(crate) critical_pair: String,
    pub(crate) material_names: Vec<String>,
    pub(crate) n_materials: usize,
    /// The wall materials whose pairs [`World::new`] set up ([`World::add_wall`] refuses others).
    pub(crate) wall_materials: Vec<u16>,
    pub(crate) pair_table: Vec<L::Pair>,
    pub(crate) max_range: f64,
    pub(crate) templates: Vec<ParticleTemplate>,
    pub(crate) walls: Vec<WorldWall>,
    pub(crate) bodies: Vec<BodyStatic>,
    pub(crate) dynamics: Vec<BodyDynamics>,
    /// Per body, the forces of the last force evaluation that a half kick has not yet applied
    /// in full (stale inside a run, between its joined passes).
    pub(crate) loads: Vec<BodyLoad>,
    pub(crate) spheres: Vec<SphereStatic>,
    pub(crate) pose: Vec<SpherePose>,
    pub(crate) motion: Vec<SphereMotion>,
    pub(crate) reference_positions: Vec<Vector3<f64>>,
    pub(crate) wall_masks: Vec<u64>,
    /// Per sphere, the parts of mesh walls near it at the last rebuild (derived, not stored in
    /// checkpoints; [`crate::wall_parts`]).
    pub(crate) wall_parts: WallParts,
    pub(crate) keys: Vec<u64>,
    pub(crate) histories: Vec<L::History>,
    /// Per listed pair: whether it touched at the last evaluation. A pair that did not has a
    /// fresh history and a zero j side, so the pass over apart pairs reads neither.
    pub(crate) active: Vec<bool>,
    pub(crate) contact_forces: Vec<JSide>,
    pub(crate) sphere_sums: Vec<(Vector3<f64>, Vector3<f64>)>,
    pub(crate) touching: usize,
    pub(crate) incidence: Incidence,
    /// The body bounds of the chunks ([`chunk_bounds`]).
    pub(crate) chunks: Vec<usize>,
    pub(crate) wall_entries: Vec<Vec<WallEntry<L::History>>>,
    /// Last step's wall-contact buffers, reused so that the step allocates nothing.
    pub(crate) wall_spare: Vec<Vec<WallEntry<L::History>>>,
    /// Each chunk's pairs found near this step and those come apart, scratch buffers kept so
    /// that the step allocates nothing.
    pub(crate) pair_scratch: Vec<PairScratch>,
    pub(crate) needs_rebuild: bool,
    pub(crate) time: f64,
    pub(crate) step: u64,
    pub(crate) next_id: u64,
    pub(crate) rebuilds: u64,
    pub(crate) removed: u64,
    pub(crate) removed_mass: f64,
    pub(crate) energy_reference: f64,
    pub(crate) energy_brought_in: f64,
    pub(crate) timings: PhaseTimings,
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

impl<L: ContactLaw> std::fmt::Debug for World<L> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("World")
            .field("law", &self.law.name())
            .field("bodies", &self.bodies.len())
            .field("spheres", &self.spheres.len())
            .field("contacts", &self.keys.len())
            .field("time", &self.time)
            .finish()
    }
}

impl<L: ContactLaw> World<L> {
    /// Builds an empty world.
    ///
    /// `materials` are named; `coefficients` holds the pair coefficients of materials `(a, b)`
    /// with `a ≤ b` (either order is accepted). Every pair of materials used by the templates and
    /// walls must be given. The time step is fixed here from the templates (at their smallest
    /// scale) and the wall materials listed in `wall_materials`.
    ///
    /// # Errors
    /// A missing pair, a parameter the law refuses, an invalid configuration, or a requested time
    /// step above the stable one.
    pub fn new(
        law: L,
        materials: Vec<(String, Material)>,
        coefficients: &[((u16, u16), PairCoefficients)],
        templates: Vec<ParticleTemplate>,
        wall_materials: &[u16],
        config: WorldConfig,
    ) -> Result<Self, EngineError> {
        let n = materials.len();
        if n == 0 || n > u16::MAX as usize {
            return Err(EngineError::invalid("materials", "give between 1 and 65535 materials"));
        }
        check_config(&config)?;
        let names: Vec<String> = materials.iter().map(|(name, _)| name.clone()).collect();
        let mut table: Vec<Option<PairCoefficients>> = vec![None; n * n];
        for &((a, b), c) in coefficients {
            let (a, b) = (a as usize, b as usize);
            if a >= n || b >= n {
                return Err(EngineError::invalid(
                    "pair coefficients",
                    format!("material index ({a}, {b}) out of range: there are {n} materials"),
                ));
            }
            table[a * n + b] = Some(c);
            table[b * n + a] = Some(c);
        }
        for t in &templates {
            for s in &t.spheres {
                if s.material as usize >= n {
                    return Err(EngineError::invalid(
                        format!("template `{}`", t.name),
                        format!("material index {} out of range", s.material),
                    ));
                }
            }
        }
        let mut used: Vec<bool> = vec![false; n];
        for t in &templates {
            for s in &t.spheres {
                used[s.material as usize] = true;
            }
        }
        let particle_used = used.clone();
        for &w in wall_materials {
            if w as usize >= n {
                return Err(EngineError::invalid(
                    "wall material",
                    format!("index {w} out of range"),
                ));
            }
        }
        // Pair constants for every pair that can meet: particle–particle and particle–wall. Pairs
        // that cannot meet get a placeholder copied from a valid pair.
        let mut pair_table: Vec<Option<L::Pair>> = vec![None; n * n];
        let mut can_meet = vec![false; n * n];
        for a in 0..n {
            for b in 0..n {
                let wall_b = wall_materials.contains(&(b as u16));
                let wall_a = wall_materials.contains(&(a as u16));
                can_meet[a * n + b] = (particle_used[a] && (particle_used[b] || wall_b))
                    || (particle_used[b] && wall_a);
            }
        }
        for a in 0..n {
            for b in 0..n {
                if !can_meet[a * n + b] {
                    continue;
                }
                let c = table[a * n + b].ok_or_else(|| EngineError::MissingPair {
                    a: names[a].clone(),
                    b: names[b].clone(),
                })?;
                let p = law.pair(&materials[a].1, &materials[b].1, &c).map_err(|source| {
                    EngineError::Param { a: names[a].clone(), b: names[b].clone(), source }
                })?;
                pair_table[a * n + b] = Some(p);
            }
        }
        let placeholder = pair_table.iter().flatten().next().copied();
        let pair_table: Vec<L::Pair> = match placeholder {
            Some(p) => pair_table.into_iter().map(|x| x.unwrap_or(p)).collect(),
            None if templates.is_empty() => Vec::new(),
            None => return Err(EngineError::invalid("templates", "no material pair can meet")),
        };

        // Smallest radius and lightest contact mass per material, at the templates' smallest
        // scale. The contact mass (not the body's mass) is what a contact on a clump sees when
        // the clump lies on a neighbour through several spheres (see the template module).
        let mut r_min = vec![f64::INFINITY; n];
        let mut m_min = vec![f64::INFINITY; n];
        let mut r_max: f64 = 0.0;
        for t in &templates {
            let s3 = t.min_scale.powi(3);
            let contact_mass = t.contact_mass() * s3;
            for s in &t.spheres {
                let m = s.material as usize;
                r_min[m] = r_min[m].min(s.radius * t.min_scale);
                m_min[m] = m_min[m].min(contact_mass);
                r_max = r_max.max(s.radius * t.max_scale);
            }
        }
        let mut critical = f64::INFINITY;
        let mut critical_pair = String::from("(none)");
        let mut max_range: f64 = 0.0;
        for a in 0..n {
            if !particle_used[a] {
                continue;
            }
            for b in 0..n {
                let p = &pair_table[a * n + b];
                let (bodies, label) = if particle_used[b] {
                    (
                        BodyPair {
                            radius_i: r_min[a],
                            radius_j: r_min[b],
                            mass_i: m_min[a],
                            mass_j: m_min[b],
                        },
                        format!("{}–{}", names[a], names[b]),
                    )
                } else if wall_materials.contains(&(b as u16)) {
                    (
                        BodyPair::against_wall(r_min[a], m_min[a]),
                        format!("{}–{} (wall)", names[a], names[b]),
                    )
                } else {
                    continue;
                };
                let dt = law.critical_time_step(p, &bodies);
                if dt < critical {
                    critical = dt;
                    critical_pair = label;
                }
                let reach = BodyPair { radius_i: r_max, radius_j: r_max, mass_i: 1.0, mass_j: 1.0 };
                max_range = max_range.max(law.interaction_range(p, &reach));
                if wall_materials.contains(&(b as u16)) {
                    max_range = max_range
                        .max(law.interaction_range(p, &BodyPair::against_wall(r_max, 1.0)));
                }
            }
        }
        if !critical.is_nan() && critical <= 0.0 && !templates.is_empty() {
            return Err(EngineError::invalid(
                "contact law",
                format!("critical time step {critical} of pair {critical_pair} is not positive"),
            ));
        }
        let stable = config.safety_factor * critical;
        let dt = match config.time_step {
            Some(dt) => {
                if !(dt.is_finite() && dt > 0.0) {
                    return Err(EngineError::invalid(
                        "time step",
                        format!("{dt} must be positive"),
                    ));
                }
                if dt > stable {
                    return Err(EngineError::UnstableTimeStep {
                        requested: dt,
                        stable,
                        critical,
                        safety: config.safety_factor,
                        pair: critical_pair,
                    });
                }
                dt
            }
            None if stable.is_finite() => stable,
            None => {
                return Err(EngineError::invalid(
                    "time step",
                    "no templates to derive a step from: give `time_step`",
                ));
            }
        };
        if !max_range.is_finite() || max_range < 0.0 {
            return Err(EngineError::invalid("interaction range", format!("{max_range}")));
        }
        Ok(Self {
            law,
            config,
            dt,
            critical_dt: critical,
            critical_pair,
            material_names: names,
            n_materials: n,
            wall_materials: wall_materials.to_vec(),
            pair_table,
            max_range,
            templates,
            walls: Vec::new(),
            bodies: Vec::new(),
            dynamics: Vec::new(),
            loads: Vec::new(),
            spheres: Vec::new(),
            pose: Vec::new(),
            motion: Vec::new(),
            reference_positions: Vec::new(),
            wall_masks: Vec::new(),
            wall_parts: WallParts::new(),
            keys: Vec::new(),
            histories: Vec::new(),
            active: Vec::new(),
            contact_forces: Vec::new(),
            sphere_sums: Vec::new(),
            touching: 0,
            incidence: Incidence::default(),
            chunks: vec![0],
            wall_entries: Vec::new(),
            wall_spare: Vec::new(),
            pair_scratch: Vec::new(),
            needs_rebuild: true,
            time: 0.0,
            step: 0,
            next_id: 0,
            rebuilds: 0,
            removed: 0,
            removed_mass: 0.0,
            energy_reference: 0.0,
            energy_brought_in: 0.0,
            timings: PhaseTimings::default(),
        })
    }

    /// Adds a wall of material `material` moving at `velocity` (m/s); returns its index.
    ///
    /// # Errors
    /// More than 64 walls, an unknown material, or one whose pairs were not set up in
    /// [`World::new`]'s `wall_materials`.
    pub fn add_wall(
        &mut self,
        name: impl Into<String>,
        shape: Box<dyn Wall>,
        material: u16,
        velocity: Vector3<f64>,
    ) -> Result<usize, EngineError> {
        let name = name.into();
        if self.walls.len() >= 64 {
            return Err(EngineError::invalid(format!("wall `{name}`"), "at most 64 walls"));
        }
        if material as usize >= self.n_materials {
            return Err(EngineError::invalid(
                format!("wall `{name}` material"),
                format!("index {material} out of range"),
            ));
        }
        // Its pairs with the particles exist only if `new` was told of it; otherwise the table
        // holds placeholders from another pair, which would be other physics without a word.
        if !self.wall_materials.contains(&material) {
            return Err(EngineError::invalid(
                format!("wall `{name}` material"),
                format!(
                    "`{}` was not among the wall materials the world was built with",
                    self.material_names[material as usize]
                ),
            ));
        }
        if !velocity.iter().all(|v| v.is_finite()) {
            return Err(EngineError::invalid(format!("wall `{name}` velocity"), "must be finite"));
        }
        self.walls.push(WorldWall {
            name,
            shape,
            material,
            velocity,
            offset: Vector3::zeros(),
            offset_at_build: Vector3::zeros(),
        });
        self.needs_rebuild = true;
        Ok(self.walls.len() - 1)
    }

    /// Changes the prescribed velocity of wall `wall` (e.g. to lift a cylinder).
    ///
    /// # Errors
    /// An unknown wall or a non-finite velocity.
    pub fn set_wall_velocity(
        &mut self,
        wall: usize,
        velocity: Vector3<f64>,
    ) -> Result<(), EngineError> {
        if !velocity.iter().all(|v| v.is_finite()) {
            return Err(EngineError::invalid("wall velocity", "must be finite"));
        }
        let w = self
            .walls
            .get_mut(wall)
            .ok_or_else(|| EngineError::invalid("wall", format!("index {wall} out of range")))?;
        w.velocity = velocity;
        Ok(())
    }

    /// Adds a body made from template `template` at scale `scale`, centre of mass at `position`,
    /// with the given orientation (body → world), velocity and angular velocity (world frame).
    /// The caller is responsible for not overlapping existing bodies (the factory checks).
    ///
    /// # Errors
    /// An unknown template, a scale outside the template's range, a non-finite value, or a
    /// position outside the domain.
    pub fn add_body(
        &mut self,
        template: usize,
        scale: f64,
        position: Vector3<f64>,
        orientation: UnitQuaternion<f64>,
        velocity: Vector3<f64>,
        angular_velocity: Vector3<f64>,
    ) -> Result<BodyId, EngineError> {
        let t = self.templates.get(template).ok_or_else(|| {
            EngineError::invalid("template", format!("index {template} out of range"))
        })?;
        let tolerance = 1e-12 * t.max_scale;
        if !(scale >= t.min_scale - tolerance && scale <= t.max_scale + tolerance) {
            return Err(EngineError::invalid(
                format!("scale of template `{}`", t.name),
                format!("{scale} outside [{}, {}]", t.min_scale, t.max_scale),
            ));
        }
        let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
        if !finite(&position) || !finite(&velocity) || !finite(&angular_velocity) {
            return Err(EngineError::invalid(
                "body state",
                "position and velocities must be finite",
            ));
        }
        if !inside(&self.config.domain, &position) {
            return Err(EngineError::invalid(
                "body position",
                format!("({}, {}, {}) is outside the domain", position.x, position.y, position.z),
            ));
        }
        let mass = t.mass * scale.powi(3);
        let moments = t.principal_moments * scale.powi(5);
        let inverse_moments = moments.map(|m| 1.0 / m);
        let rotates = !t.is_single_sphere();
        let orientation = if rotates { orientation } else { UnitQuaternion::identity() };
        let angular_momentum = orientation.transform_vector(
            &orientation.inverse_transform_vector(&angular_velocity).component_mul(&moments),
        );
        let id = self.next_id;
        self.next_id += 1;
        let body_index = self.bodies.len() as u32;
        let first_sphere = self.spheres.len() as u32;
        for s in &t.spheres {
            let offset = s.offset * scale;
            let world = position + orientation.transform_vector(&offset);
            let omega = angular_velocity;
            self.spheres.push(SphereStatic {
                body: body_index,
                offset,
                has_offset: offset != Vector3::zeros(),
            });
            self.pose.push(SpherePose { position: world, radius: s.radius * scale });
            self.motion.push(SphereMotion {
                velocity: velocity + omega.cross(&(world - position)),
                angular_velocity: omega,
                mass,
                body: body_index,
                material: s.material,
            });
            self.reference_positions.push(world);
            self.wall_masks.push(0);
            self.wall_parts.push_empty();
        }
        self.bodies.push(BodyStatic {
            id,
            template: template as u32,
            scale,
            mass,
            inverse_mass: 1.0 / mass,
            inverse_moments,
            first_sphere,
            sphere_count: t.spheres.len() as u32,
            rotates,
        });
        let dynamics = BodyDynamics { position, velocity, angular_momentum, orientation };
        self.energy_brought_in +=
            body_energy(&self.bodies[body_index as usize], &dynamics, &self.config.gravity);
        self.dynamics.push(dynamics);
        self.loads.push(BodyLoad { force: self.config.gravity * mass, torque: Vector3::zeros() });
        self.needs_rebuild = true;
        // Bodies are appended, so existing chunks and their wall contacts stay as they are.
        append_to_chunks(&mut self.chunks, &self.bodies, self.config.chunk_spheres);
        self.wall_entries.resize_with(self.chunks.len() - 1, Vec::new);
        Ok(id)
    }

    /// Advances the world by one time step.
    ///
    /// # Errors
    /// [`EngineError::BlowUp`] when a position or velocity becomes non-finite, a body leaves the
    /// domain, or the energy jumps; the state is then that of the failed step (keep a clone or a
    /// checkpoint to have the last good one).
    pub fn step(&mut self) -> Result<(), EngineError> {
        self.run(1)
    }

    /// Advances by `steps` steps, stopping at the first error.
    ///
    /// The same bits as `steps` calls of [`World::step`], but faster: between two steps inside
    /// the run, the second half kick of one and the first half kick and drift of the next are
    /// made in one pass over the bodies (each body's arithmetic in the same order as two passes
    /// would make it), which reads and writes the per-body state once instead of twice. A step
    /// that ends with a removal below the sink or an energy check is finished on its own first,
    /// since those look at the finished state; so is the run's last step, so that the world
    /// between calls is always at the end of a step.
    ///
    /// # Errors
    /// As [`World::step`].
    pub fn run(&mut self, steps: u64) -> Result<(), EngineError> {
        if steps == 0 {
            return Ok(());
        }
        let mut clock = std::time::Instant::now();
        let mut advanced = self.advance_pass();
        lap(&mut clock, &mut self.timings.integrate);
        for k in 0..steps {
            self.forces_of_step(advanced, &mut clock)?;
            let last = k + 1 == steps;
            let energy_due = self.config.energy_check_interval > 0
                && self.step.is_multiple_of(self.config.energy_check_interval);
            if !last && !advanced.sunk && !energy_due {
                advanced = self.finish_and_advance_pass();
                lap(&mut clock, &mut self.timings.sum_and_kick);
                continue;
            }
            self.finish_pass();
            lap(&mut clock, &mut self.timings.sum_and_kick);
            if advanced.sunk {
                self.remove_sunk();
            }
            if energy_due {
                self.check_energy()?;
            }
            if !last {
                advanced = self.advance_pass();
                lap(&mut clock, &mut self.timings.integrate);
            }
        }
        Ok(())
    }

    /// The rest of a step after its first half kick and drift (`advanced`): the health check,
    /// the walls' motion, a neighbour rebuild when due, and the contact forces.
    fn forces_of_step(
        &mut self,
        advanced: Advanced,
        clock: &mut std::time::Instant,
    ) -> Result<(), EngineError> {
        let dt = self.dt;
        self.time += dt;
        self.step += 1;
        if let Some((k, not_finite)) = advanced.bad {
            let body = self.bodies[k].id;
            let kind = if not_finite {
                BlowUp::NotFinite { body }
            } else {
                BlowUp::LeftDomain { body, position: self.dynamics[k].position }
            };
            return Err(EngineError::BlowUp { step: self.step, time: self.time, kind });
        }
        // 3. Walls move.
        let mut max_wall_disp2: f64 = 0.0;
        for w in &mut self.walls {
            w.offset += w.velocity * dt;
            max_wall_disp2 = max_wall_disp2.max((w.offset - w.offset_at_build).norm_squared());
        }
        let half_skin2 = 0.25 * self.config.skin * self.config.skin;
        if self.needs_rebuild || advanced.max_disp2 > half_skin2 || max_wall_disp2 > half_skin2 {
            self.rebuild();
        }
        lap(clock, &mut self.timings.neighbours);

        // 4. Forces: pairs (summed on sphere i at once) and walls, one pass per chunk.
        let wall_work = self.compute_forces();
        self.energy_brought_in += wall_work;
        lap(clock, &mut self.timings.forces);
        Ok(())
    }

    /// The first sphere of each of the bodies `starts`, then the sphere count: the sphere
    /// bounds of pieces of bodies that begin there.
    fn sphere_bounds_of(&self, starts: impl Iterator<Item = usize>) -> Vec<usize> {
        starts.map(|b| self.bodies[b].first_sphere as usize).chain([self.spheres.len()]).collect()
    }

    /// 1–2. Half kick, drift, health check and sphere placement, one pass per body task.
    fn advance_pass(&mut self) -> Advanced {
        self.body_pass(BodyPassKind::Advance)
    }

    /// 5. The j sides, bodies and the second half kick, one pass per body task.
    fn finish_pass(&mut self) {
        self.body_pass(BodyPassKind::Finish);
    }

    /// Step 5 of one step and steps 1–2 of the next in one pass ([`World::run`]).
    fn finish_and_advance_pass(&mut self) -> Advanced {
        self.body_pass(BodyPassKind::FinishAndAdvance)
    }

    /// The per-body passes: the finish of a step, the advance of the next, or both in turn for
    /// each body, as `kind` says.
    fn body_pass(&mut self, kind: BodyPassKind) -> Advanced {
        let task_bodies = self.body_task_bounds();
        let task_spheres =
            self.sphere_bounds_of(task_bodies[..task_bodies.len() - 1].iter().copied());
        self.sphere_sums.resize(self.pose.len(), (Vector3::zeros(), Vector3::zeros()));
        let pose_tasks = split_mut(&mut self.pose, &task_spheres);
        let motion_tasks = split_mut(&mut self.motion, &task_spheres);
        let sum_tasks = split_mut(&mut self.sphere_sums, &task_spheres);
        let shared = BodyPassInputs {
            spheres: &self.spheres,
            refs: &self.reference_positions,
            inc: &self.incidence,
            jsides: &self.contact_forces,
            gravity: self.config.gravity,
            damping: self.config.global_damping,
            dt: self.dt,
            domain: self.config.domain,
            sink: self.config.sink_below.unwrap_or(f64::NEG_INFINITY),
            kind,
        };
        let bodies = &self.bodies;
        split_mut(&mut self.dynamics, &task_bodies)
            .into_par_iter()
            .zip(split_mut(&mut self.loads, &task_bodies))
            .zip(pose_tasks)
            .zip(motion_tasks)
            .zip(sum_tasks)
            .enumerate()
            .with_max_len(1)
            .map(|(t, ((((dynamics, loads), pose), motion), sums))| {
                let first = task_bodies[t];
                let task = BodyTask {
                    first_body: first,
                    first_sphere: task_spheres[t],
                    bodies: &bodies[first..first + dynamics.len()],
                    dynamics,
                    loads,
                    pose,
                    motion,
                    sums,
                };
                body_chunk(&shared, task)
            })
            .reduce(|| Advanced::NOTHING, Advanced::merge)
    }

    /// The body bounds of the per-body passes' tasks: the first body of each task, then the body
    /// count. A task ends at the first body that starts at or after a multiple of
    /// [`BODY_TASK_SPHERES`]; the bounds are found by bisection on the bodies' first spheres (a
    /// few dozen searches, not a walk over every body each step). No bodies, no task.
    fn body_task_bounds(&self) -> Vec<usize> {
        let n = self.bodies.len();
        if n == 0 {
            return vec![0];
        }
        let mut bounds = vec![0];
        for start in (BODY_TASK_SPHERES..self.spheres.len()).step_by(BODY_TASK_SPHERES) {
            let b = self.bodies.partition_point(|b| (b.first_sphere as usize) < start);
            if b > bounds[bounds.len() - 1] && b < n {
                bounds.push(b);
            }
        }
        bounds.push(n);
        bounds
    }

    /// First sphere of every body chunk, and the sphere count at the end.
    pub(crate) fn chunk_sphere_bounds(&self) -> Vec<usize> {
        self.sphere_bounds_of(self.chunks[..self.chunks.len() - 1].iter().copied())
    }

    /// Groups wall contacts (in sphere order) by the chunk of their sphere's body.
    pub(crate) fn group_wall_entries(
        &self,
        entries: Vec<WallEntry<L::History>>,
    ) -> Vec<Vec<WallEntry<L::History>>> {
        let mut grouped: Vec<Vec<WallEntry<L::History>>> = vec![Vec::new(); self.chunks.len() - 1];
        let mut chunk = 0;
        for e in entries {
            let body = self.spheres[e.sphere as usize].body as usize;
            // Entries come in sphere order, hence in body and chunk order.
            while body >= self.chunks[chunk + 1] {
                chunk += 1;
            }
            grouped[chunk].push(e);
        }
        grouped
    }

    /// Contact forces of every pair (i side summed into `sphere_sums`; the j side too when
    /// sphere j is in the same chunk, into `contact_forces` when it is not) and every
    /// sphere–wall contact. Returns the work done by moving walls
    /// on the particles over this step (J).
    ///
    /// The chunks' sphere ranges are taken here, after any rebuild: a rebuild may sort bodies of
    /// different sphere counts and so move them, and the wall contacts are grouped by the new
    /// chunks (revision 3 took them before the rebuild; VALIDATION E22).
    fn compute_forces(&mut self) -> f64 {
        let bounds = &self.chunk_sphere_bounds();
        let chunks = self.chunks.len() - 1;
        self.wall_entries.resize_with(chunks, Vec::new);
        self.wall_spare.resize_with(chunks, Vec::new);
        self.pair_scratch.resize_with(chunks, PairScratch::default);
        self.contact_forces.resize(self.incidence.j_list.len(), JSide::ZERO);
        self.active.resize(self.keys.len(), false);
        self.sphere_sums.resize(self.pose.len(), (Vector3::zeros(), Vector3::zeros()));
        let shared = ForceInputs {
            law: &self.law,
            table: &self.pair_table,
            n_materials: self.n_materials,
            dt: self.dt,
            max_range: self.max_range,
            pose: &self.pose,
            motion: &self.motion,
            dynamics: &self.dynamics,
            keys: &self.keys,
            i_start: &self.incidence.i_start,
            cross_slot: &self.incidence.cross_slot,
            masks: &self.wall_masks,
            parts: &self.wall_parts,
            walls: &self.walls,
        };
        let inc = &self.incidence;
        let pair_bounds: Vec<usize> = bounds.iter().map(|&s| inc.i_start[s] as usize).collect();
        let histories = split_mut(&mut self.histories, &pair_bounds);
        let cross_bounds: Vec<usize> =
            bounds.iter().map(|&s| inc.cross_start[s] as usize).collect();
        let jsides = split_mut(&mut self.contact_forces, &cross_bounds);
        let active = split_mut(&mut self.active, &pair_bounds);
        let sums = split_mut(&mut self.sphere_sums, bounds);
        // Each chunk's share, in chunk order; then handed out heaviest first (by listed pairs),
        // so that the last pieces the threads share are light ones. The order of the pieces
        // changes no bit: each writes only its own slices, and the totals are folded in chunk
        // order below.
        let mut pieces: Vec<_> = histories
            .into_iter()
            .zip(jsides)
            .zip(active)
            .zip(sums)
            .zip(self.wall_entries.iter_mut().zip(self.wall_spare.iter_mut()))
            .zip(self.pair_scratch.iter_mut())
            .enumerate()
            .collect();
        pieces.sort_by_key(|(c, _)| std::cmp::Reverse(pair_bounds[c + 1] - pair_bounds[*c]));
        let mut totals = pieces
            .into_par_iter()
            .with_max_len(1)
            .map(|(c, (((((histories, jsides), active), sums), (entries, spare)), scratch))| {
                let spheres = bounds[c]..bounds[c + 1];
                let state = PairState {
                    first: pair_bounds[c],
                    first_crossing: cross_bounds[c],
                    histories,
                    jsides,
                    active,
                };
                let pairs =
                    PairSlices { state, near: &mut scratch.near, apart: &mut scratch.apart };
                let touching = pair_chunk(&shared, spheres.clone(), pairs, sums);
                // Last step's contacts move to the spare buffer and are looked up there.
                std::mem::swap(entries, spare);
                entries.clear();
                let (work, wall_touching) = wall_chunk(&shared, spheres, spare, entries, sums);
                (c, work, touching + wall_touching)
            })
            .collect::<Vec<(usize, f64, usize)>>();
        totals.sort_unstable_by_key(|&(c, _, _)| c);
        let (work, touching) =
            totals.into_iter().fold((0.0, 0), |(w, t), (_, cw, ct)| (w + cw, t + ct));
        self.touching = touching;
        work
    }

    /// Rebuilds the neighbour list and the wall candidates from the current positions.
    fn rebuild(&mut self) {
        let interval = self.config.sort_interval;
        if interval > 0 && self.rebuilds.is_multiple_of(interval) {
            self.sort_spatially();
        }
        let margin = self.config.skin + self.max_range;
        let grid: Vec<GridSphere> = self
            .pose
            .par_iter()
            .zip(&self.motion)
            .with_min_len(1024)
            .map(|(p, m)| GridSphere { position: p.position, radius: p.radius, body: m.body })
            .collect();
        let keys = neighbour::find_pairs(&grid, margin);
        self.histories = neighbour::merge_histories(&self.keys, &self.histories, &keys);
        self.keys = keys;
        self.incidence = Incidence::build(&self.keys, &self.chunk_sphere_bounds());
        self.clear_j_sides();
        // Wall candidates: every wall, and every mesh triangle, within radius + margin.
        (self.wall_masks, self.wall_parts) = find_wall_candidates(&self.walls, &self.pose, margin);
        for w in &mut self.walls {
            w.offset_at_build = w.offset;
        }
        self.reference_positions.clear();
        self.reference_positions
            .par_extend(self.pose.par_iter().with_min_len(1024).map(|k| k.position));
        self.needs_rebuild = false;
        self.rebuilds += 1;
    }

    /// Zeroes every pair's j side (after the pair list changed) and marks as active exactly the
    /// pairs whose history is not fresh.
    pub(crate) fn clear_j_sides(&mut self) {
        self.contact_forces.clear();
        self.contact_forces.resize(self.incidence.j_list.len(), JSide::ZERO);
        let fresh = L::History::default();
        self.active.clear();
        self.active.par_extend(self.histories.par_iter().with_min_len(4096).map(|h| *h != fresh));
    }

    /// Removes bodies whose centre fell below the sink, keeping the order of the rest. Called
    /// only when the advance pass found one ([`Advanced::sunk`]; the finish moves no body).
    fn remove_sunk(&mut self) {
        let Some(sink) = self.config.sink_below else { return };
        let mut kept = Vec::with_capacity(self.bodies.len());
        for (k, (b, d)) in self.bodies.iter().zip(&self.dynamics).enumerate() {
            if d.position.z >= sink {
                kept.push(k as u32);
            } else {
                self.removed += 1;
                self.removed_mass += b.mass;
                self.energy_brought_in -= body_energy(b, d, &self.config.gravity);
            }
        }
        self.rearrange(&kept);
        self.needs_rebuild = true;
    }

    /// Puts the bodies in the Morton (Z-curve) order of the grid cells of their centres, so that
    /// bodies near in space are near in memory: the spheres a pair loop reads as partners, and
    /// the j sides the summation gathers, are then mostly in cache. Cells are the neighbour grid's
    /// (twice the largest radius plus the skin); ties keep the previous order, so the result
    /// depends on the positions only.
    fn sort_spatially(&mut self) {
        if self.bodies.len() < 2 {
            return;
        }
        let mut lo = Vector3::repeat(f64::INFINITY);
        for d in &self.dynamics {
            lo = lo.inf(&d.position);
        }
        let r_max = self.pose.iter().map(|p| p.radius).fold(0.0, f64::max);
        let cell = 2.0 * r_max + self.config.skin + self.max_range;
        let inverse = if cell > 0.0 && cell.is_finite() { 1.0 / cell } else { 1.0 };
        let mut order: Vec<(u64, u32)> = self
            .dynamics
            .iter()
            .enumerate()
            .map(|(k, d)| {
                let c = (d.position - lo) * inverse;
                let coordinate =
                    |x: f64| if x.is_finite() { x.clamp(0.0, 2_097_151.0) as u64 } else { 0 };
                (morton(coordinate(c.x), coordinate(c.y), coordinate(c.z)), k as u32)
            })
            .collect();
        order.sort_unstable();
        if order.iter().enumerate().all(|(k, &(_, old))| old as usize == k) {
            return;
        }
        let order: Vec<u32> = order.into_iter().map(|(_, old)| old).collect();
        self.rearrange(&order);
    }

    /// Re-lays the bodies out in `order` (`order[new] = old` body index; bodies not listed are
    /// dropped with their spheres, pairs and wall contacts). Pair keys are renumbered — a pair
    /// whose spheres swap roles gets its history turned round ([`ContactLaw::swap_history`]) —
    /// and re-sorted; j sides are cleared (the next force pass recomputes them).
    fn rearrange(&mut self, order: &[u32]) {
        let n_spheres: usize =
            order.iter().map(|&b| self.bodies[b as usize].sphere_count as usize).sum();
        let mut sphere_map = vec![u32::MAX; self.spheres.len()];
        let mut bodies = Vec::with_capacity(order.len());
        let mut dynamics = Vec::with_capacity(order.len());
        let mut loads = Vec::with_capacity(order.len());
        let mut spheres = Vec::with_capacity(n_spheres);
        let mut pose = Vec::with_capacity(n_spheres);
        let mut motion = Vec::with_capacity(n_spheres);
        let mut refs = Vec::with_capacity(n_spheres);
        let mut masks = Vec::with_capacity(n_spheres);
        let mut old_spheres = Vec::with_capacity(n_spheres);
        for (new_body, &old_body) in order.iter().enumerate() {
            let b = &self.bodies[old_body as usize];
            let mut nb = *b;
            nb.first_sphere = spheres.len() as u32;
            let range = b.first_sphere as usize..(b.first_sphere + b.sphere_count) as usize;
            for (s, slot) in range.clone().zip(&mut sphere_map[range]) {
                *slot = spheres.len() as u32;
                let mut st = self.spheres[s];
                st.body = new_body as u32;
                spheres.push(st);
                pose.push(self.pose[s]);
                let mut m = self.motion[s];
                m.body = new_body as u32;
                motion.push(m);
                refs.push(self.reference_positions[s]);
                masks.push(self.wall_masks[s]);
                old_spheres.push(s);
            }
            bodies.push(nb);
            dynamics.push(self.dynamics[old_body as usize]);
            loads.push(self.loads[old_body as usize]);
        }
        let mut pairs: Vec<(u64, L::History)> = self
            .keys
            .iter()
            .zip(&self.histories)
            .filter_map(|(&key, h)| {
                let (i, j) = split_key(key);
                let (i, j) = (sphere_map[i as usize], sphere_map[j as usize]);
                if i == u32::MAX || j == u32::MAX {
                    return None;
                }
                let mut h = *h;
                if i > j {
                    L::swap_history(&mut h);
                }
                Some((neighbour::pair_key(i, j), h))
            })
            .collect();
        if !pairs.is_sorted_by_key(|p| p.0) {
            pairs.par_sort_unstable_by_key(|p| p.0);
        }
        let (keys, histories): (Vec<u64>, Vec<L::History>) = pairs.into_iter().unzip();
        let mut entries: Vec<WallEntry<L::History>> = std::mem::take(&mut self.wall_entries)
            .into_iter()
            .flatten()
            .filter_map(|mut e| {
                let s = sphere_map[e.sphere as usize];
                (s != u32::MAX).then(|| {
                    e.sphere = s;
                    e
                })
            })
            .collect();
        // Stable: one sphere's contacts keep their order.
        entries.sort_by_key(|e| e.sphere);
        self.bodies = bodies;
        self.dynamics = dynamics;
        self.loads = loads;
        self.spheres = spheres;
        self.pose = pose;
        self.motion = motion;
        self.reference_positions = refs;
        self.wall_masks = masks;
        self.wall_parts = self.wall_parts.permuted(&old_spheres);
        self.keys = keys;
        self.histories = histories;
        self.chunks = chunk_bounds(&self.bodies, self.config.chunk_spheres);
        self.incidence = Incidence::build(&self.keys, &self.chunk_sphere_bounds());
        self.clear_j_sides();
        self.wall_entries = self.group_wall_entries(entries);
    }

    fn check_energy(&mut self) -> Result<(), EngineError> {
        let now = self.mechanical_energy();
        let before = self.energy_reference + self.energy_brought_in;
        let height = self.config.domain.max.z - self.config.domain.min.z;
        let mass: f64 = self.bodies.iter().map(|b| b.mass).sum();
        let scale = self.kinetic_energy().max(0.0) + mass * self.config.gravity.norm() * height;
        let allowed = self.config.energy_jump_fraction * scale;
        if now - before > allowed {
            return Err(EngineError::BlowUp {
                step: self.step,
                time: self.time,
                kind: BlowUp::EnergyJump { before, after: now, allowed },
            });
        }
        self.energy_reference = now;
        self.energy_brought_in = 0.0;
        Ok(())
    }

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

    /// Sets the state of body `index` (for tests and prescribed motion). Forces are kept.
    ///
    /// # Errors
    /// An unknown body or non-finite values.
    pub fn set_body_velocity(
        &mut self,
        index: usize,
        velocity: Vector3<f64>,
        angular_velocity: Vector3<f64>,
    ) -> Result<(), EngineError> {
        if !velocity.iter().chain(angular_velocity.iter()).all(|x| x.is_finite()) {
            return Err(EngineError::invalid("body velocity", "must be finite"));
        }
        let b = *self
            .bodies
            .get(index)
            .ok_or_else(|| EngineError::invalid("body", format!("index {index} out of range")))?;
        let d = &mut self.dynamics[index];
        let moments = b.inverse_moments.map(|x| 1.0 / x);
        d.velocity = velocity;
        d.angular_momentum = d.orientation.transform_vector(
            &d.orientation.inverse_transform_vector(&angular_velocity).component_mul(&moments),
        );
        Ok(())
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

fn body_energy(b: &BodyStatic, d: &BodyDynamics, gravity: &Vector3<f64>) -> f64 {
    d.kinetic_energy(b) - b.mass * gravity.dot(&d.position)
}

fn inside(domain: &Domain, p: &Vector3<f64>) -> bool {
    (0..3).all(|k| p[k] >= domain.min[k] && p[k] <= domain.max[k])
}

fn check_config(c: &WorldConfig) -> Result<(), EngineError> {
    if !c.gravity.iter().all(|g| g.is_finite()) {
        return Err(EngineError::invalid("gravity", "must be finite"));
    }
    if !(c.safety_factor > 0.0 && c.safety_factor <= 1.0) {
        return Err(EngineError::invalid(
            "safety_factor",
            format!("{} must be in (0, 1]", c.safety_factor),
        ));
    }
    if !(c.skin.is_finite() && c.skin > 0.0) {
        return Err(EngineError::invalid("skin", format!("{} must be positive", c.skin)));
    }
    if c.chunk_spheres == 0 {
        return Err(EngineError::invalid("chunk_spheres", "0: a chunk must hold spheres"));
    }
    if !(c.global_damping.is_finite() && c.global_damping >= 0.0) {
        return Err(EngineError::invalid(
            "global_damping",
            format!("{} must be ≥ 0", c.global_damping),
        ));
    }
    let d = &c.domain;
    if !(0..3).all(|k| d.min[k].is_finite() && d.max[k].is_finite() && d.min[k] < d.max[k]) {
        return Err(EngineError::invalid("domain", "min must be below max on every axis"));
    }
    if !(c.energy_jump_fraction.is_finite() && c.energy_jump_fraction > 0.0) {
        return Err(EngineError::invalid("energy_jump_fraction", "must be positive"));
    }
    Ok(())
}

/// Whether two spheres whose centres are `distance2` apart (squared) are within the law's range
/// of each other, so that their pair has a force this step.
#[inline(always)]
fn within_range<L: ContactLaw>(
    law: &L,
    pair: &L::Pair,
    (pa, ma): (&SpherePose, &SphereMotion),
    (pb, mb): (&SpherePose, &SphereMotion),
    distance2: f64,
) -> bool {
    let reach = pa.radius + pb.radius;
    let bodies =
        BodyPair { radius_i: pa.radius, radius_j: pb.radius, mass_i: ma.mass, mass_j: mb.mass };
    let limit = reach + law.interaction_range(pair, &bodies);
    distance2 < limit * limit
}

/// Up to [`LANES`] pairs of a chunk within reach (of the largest range), waiting to be
/// evaluated together.
#[derive(Clone, Copy, Default)]
struct LaneGroup {
    len: usize,
    /// Each pair's sphere *i*, sphere *j* and slot in the per-pair arrays.
    i: [usize; LANES],
    j: [usize; LANES],
    slot: [usize; LANES],
}

/// The kinematics of a full group of sphere pairs, in the lanes of `arch`.
///
/// Each lane is computed as a single pair was before lanes (engine revision 3): the normal
/// from the centres, the overlap, and the contact points at dem-contact's lever arms
/// `Rᵢ − δ R*/Rᵢ` (the laws' torque arms, so that contact work and torque agree), with one
/// division: R*/Rᵢ = Rⱼ/(Rᵢ + Rⱼ).
#[inline(always)]
fn group_kinematics<A: LaneArch>(
    arch: A,
    group: &LaneGroup,
    (pose, motion): (&[SpherePose], &[SphereMotion]),
    // `Some` for a law whose rolling lever is the body's (a constant per law: no branch remains).
    dynamics: Option<&[BodyDynamics]>,
    dt: f64,
) -> KinematicsLanes<A> {
    let pa: [&SpherePose; LANES] = std::array::from_fn(|k| &pose[group.i[k]]);
    let pb: [&SpherePose; LANES] = std::array::from_fn(|k| &pose[group.j[k]]);
    let ma: [&SphereMotion; LANES] = std::array::from_fn(|k| &motion[group.i[k]]);
    let mb: [&SphereMotion; LANES] = std::array::from_fn(|k| &motion[group.j[k]]);
    let radius_a = Lanes::from_fn(arch, |k| pa[k].radius);
    let radius_b = Lanes::from_fn(arch, |k| pb[k].radius);
    let delta =
        Vector3s::from_fn(arch, |k| pb[k].position) - Vector3s::from_fn(arch, |k| pa[k].position);
    let distance = delta.norm_squared().sqrt();
    let normal = distance
        .gt(Lanes::splat(arch, 0.0))
        .select3(delta.scale(1.0 / distance), Vector3s::splat(arch, Vector3::z()));
    let reach = radius_a + radius_b;
    let overlap = reach - distance;
    let inverse_sum = 1.0 / reach;
    let arm_a = normal.scale(radius_a - overlap * radius_b * inverse_sum);
    let arm_b = (-normal).scale(radius_b - overlap * radius_a * inverse_sum);
    let spin_a = Vector3s::from_fn(arch, |k| ma[k].angular_velocity);
    let spin_b = Vector3s::from_fn(arch, |k| mb[k].angular_velocity);
    let relative_velocity = (Vector3s::from_fn(arch, |k| ma[k].velocity) + spin_a.cross(&arm_a))
        - (Vector3s::from_fn(arch, |k| mb[k].velocity) + spin_b.cross(&arm_b));
    KinematicsLanes {
        normal,
        overlap,
        bodies: BodyPairs {
            radius_i: radius_a,
            radius_j: radius_b,
            mass_i: Lanes::from_fn(arch, |k| ma[k].mass),
            mass_j: Lanes::from_fn(arch, |k| mb[k].mass),
        },
        relative_velocity,
        angular_velocity_i: spin_a,
        angular_velocity_j: spin_b,
        dt,
        centre_offset_i: centre_offsets(arch, &pa, &ma, dynamics),
        centre_offset_j: centre_offsets(arch, &pb, &mb, dynamics),
    }
}

/// The touching spheres' centres relative to their bodies' centres of mass (m), for a law
/// whose rolling lever is the body's ([`ContactLaw::USES_BODY_LEVER`]); zero otherwise, and for
/// a single sphere (placed at its body's position to the bit).
#[inline(always)]
fn centre_offsets<A: LaneArch>(
    arch: A,
    pose: &[&SpherePose; LANES],
    motion: &[&SphereMotion; LANES],
    dynamics: Option<&[BodyDynamics]>,
) -> Vector3s<A> {
    match dynamics {
        Some(dynamics) => Vector3s::from_fn(arch, |k| {
            pose[k].position - dynamics[motion[k].body as usize].position
        }),
        None => Vector3s::zeros(arch),
    }
}

/// The force of one sphere–wall contact, or `None` (the contact is dropped) when apart.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn wall_force<L: ContactLaw>(
    law: &L,
    pair: &L::Pair,
    p: &SpherePose,
    m: &SphereMotion,
    wall: &WorldWall,
    contact: &WallContact,
    body_position: Vector3<f64>,
    dt: f64,
    history: &mut L::History,
) -> Option<ContactForce> {
    let bodies = BodyPair::against_wall(p.radius, m.mass);
    let overlap = p.radius - contact.distance;
    if overlap <= -law.interaction_range(pair, &bodies) {
        return None;
    }
    let normal = -contact.normal.into_inner();
    let (lever, _) = dem_contact::lever_arms(&bodies, overlap);
    let arm = normal * lever;
    let relative_velocity = m.velocity + m.angular_velocity.cross(&arm) - wall.velocity;
    let centre_offset_i =
        if L::USES_BODY_LEVER { p.position - body_position } else { Vector3::zeros() };
    let kinematics = Kinematics {
        normal,
        overlap,
        bodies,
        relative_velocity,
        angular_velocity_i: m.angular_velocity,
        angular_velocity_j: Vector3::zeros(),
        dt,
        centre_offset_i,
        centre_offset_j: Vector3::zeros(),
    };
    Some(law.force(pair, &kinematics, history))
}

/// What every chunk of the force pass reads.
struct ForceInputs<'a, L: ContactLaw> {
    law: &'a L,
    table: &'a [L::Pair],
    n_materials: usize,
    dt: f64,
    max_range: f64,
    pose: &'a [SpherePose],
    motion: &'a [SphereMotion],
    /// The bodies' poses, read only by a law whose rolling lever is the body's.
    dynamics: &'a [BodyDynamics],
    keys: &'a [u64],
    i_start: &'a [u32],
    /// Each pair's place in the compact j-side store ([`Incidence::cross_slot`]).
    cross_slot: &'a [u32],
    masks: &'a [u64],
    parts: &'a WallParts,
    walls: &'a [WorldWall],
}

/// One chunk's share of what the force pass writes per pair, and its scratch.
struct PairSlices<'a, H> {
    state: PairState<'a, H>,
    /// Scratch for the pairs found near.
    near: &'a mut Vec<NearPair>,
    /// Scratch for the slots of the pairs that touched and are now apart.
    apart: &'a mut Vec<u32>,
}

/// A chunk's scratch buffers of the force pass, kept so that the step allocates nothing.
#[derive(Clone, Debug, Default)]
pub(crate) struct PairScratch {
    near: Vec<NearPair>,
    apart: Vec<u32>,
}

/// One chunk's share of the per-pair arrays, which start at pair `first`, and of the compact
/// j sides of crossing pairs, which start at `first_crossing`.
struct PairState<'a, H> {
    first: usize,
    first_crossing: usize,
    histories: &'a mut [H],
    jsides: &'a mut [JSide],
    active: &'a mut [bool],
}

impl<H: Default> PairState<'_, H> {
    /// The j side of the chunk's pair `c` (a local slot), which must cross the chunk's border.
    #[inline(always)]
    fn jside_mut(&mut self, cross_slot: &[u32], c: usize) -> &mut JSide {
        &mut self.jsides[cross_slot[self.first + c] as usize - self.first_crossing]
    }

    /// A pair that touched is apart: a fresh history and no j side. Written only for a pair
    /// that touched, so that the many listed-but-apart pairs cost one byte each.
    #[inline(always)]
    fn forget(&mut self, cross_slot: &[u32], c: usize) {
        self.histories[c] = H::default();
        self.active[c] = false;
        if cross_slot[self.first + c] != neighbour::NOT_CROSSING {
            *self.jside_mut(cross_slot, c) = JSide::ZERO;
        }
    }
}

/// Declares `$name`, which runs the `#[inline(always)]` function `$body` compiled for the best
/// instruction set this CPU has (AVX2 and its three-operand encoding where present, found at
/// run time by `pulp`), so that the default portable build still gets it in the hot passes.
///
/// The results do not change by a bit: Rust never lets LLVM contract `a * b + c` into a fused
/// multiply–add, and every instruction used instead rounds as the SSE2 one does;
/// `results_change_only_with_the_engine_revision` pins this. (A closure passed to
/// `pulp::Arch::dispatch` is not inlined into the feature-enabled copy once it is large, so
/// each pass has its own `WithSimd` operation whose `with_simd` is `#[inline(always)]`.)
macro_rules! best_instructions {
    (
        $(#[$attr:meta])*
        fn $name:ident<$($life:lifetime),* $(; $gen:ident: $bound:path)?>(
            $($arg:ident: $ty:ty),* $(,)?
        ) -> $ret:ty = $body:ident;
    ) => {
        $(#[$attr])*
        #[inline(never)]
        #[allow(clippy::too_many_arguments)]
        fn $name<$($life,)* $($gen: $bound)?>($($arg: $ty),*) -> $ret {
            #[allow(non_camel_case_types)]
            struct Operation<$($life,)* $($gen: $bound)?> {
                $($arg: $ty),*
            }
            impl<$($life,)* $($gen: $bound)?> pulp::WithSimd for Operation<$($life,)* $($gen)?> {
                type Output = $ret;
                #[inline(always)]
                fn with_simd<S: pulp::Simd>(self, _simd: S) -> $ret {
                    let Self { $($arg),* } = self;
                    $body($($arg),*)
                }
            }
            pulp::Arch::new().dispatch(Operation { $($arg),* })
        }
    };
}

/// [`pair_chunk_body`] with the contact laws in AVX lanes where the CPU has AVX2 (compiled for
/// it and chosen at run time), in portable lanes elsewhere; the results are the same bits.
fn pair_chunk<L: ContactLaw>(
    inputs: &ForceInputs<'_, L>,
    spheres: std::ops::Range<usize>,
    pairs: PairSlices<'_, L::History>,
    sums: &mut [(Vector3<f64>, Vector3<f64>)],
) -> usize {
    #[cfg(target_arch = "x86_64")]
    if let Some(avx) = dem_contact::Avx::try_new() {
        struct Operation<'a, 'b, 'c, 'd, L: ContactLaw> {
            avx: dem_contact::Avx,
            inputs: &'a ForceInputs<'b, L>,
            spheres: std::ops::Range<usize>,
            pairs: PairSlices<'c, L::History>,
            sums: &'d mut [(Vector3<f64>, Vector3<f64>)],
        }
        impl<L: ContactLaw> pulp::WithSimd for Operation<'_, '_, '_, '_, L> {
            type Output = usize;
            #[inline(always)]
            fn with_simd<S: pulp::Simd>(self, _simd: S) -> usize {
                pair_chunk_body(self.avx, self.inputs, self.spheres, self.pairs, self.sums)
            }
        }
        return pulp::Simd::vectorize(avx.0, Operation { avx, inputs, spheres, pairs, sums });
    }
    pair_chunk_body(dem_contact::Portable, inputs, spheres, pairs, sums)
}

best_instructions! {
    /// [`wall_chunk_body`] compiled for the best instruction set.
    fn wall_chunk<'a, 'b, 'c, 'd, 'e; L: ContactLaw>(
        inputs: &'a ForceInputs<'b, L>,
        spheres: std::ops::Range<usize>,
        old: &'c [WallEntry<L::History>],
        entries: &'d mut Vec<WallEntry<L::History>>,
        sums: &'e mut [(Vector3<f64>, Vector3<f64>)],
    ) -> (f64, usize) = wall_chunk_body;
}

best_instructions! {
    /// [`body_chunk_body`] compiled for the best instruction set.
    fn body_chunk<'a, 'b, 'c>(
        shared: &'a BodyPassInputs<'b>,
        task: BodyTask<'c>,
    ) -> Advanced = body_chunk_body;
}

/// Evaluates a group of near pairs in the lanes of `arch` and stores the results: each i
/// side added to its sphere's sum, the j side, the history and the touch flag per pair. Returns
/// the number of pairs.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn evaluate_group<L: ContactLaw, A: LaneArch>(
    arch: A,
    inputs: &ForceInputs<'_, L>,
    group: &mut LaneGroup,
    state: &mut PairState<'_, L::History>,
    sums: &mut [(Vector3<f64>, Vector3<f64>)],
    first_sphere: usize,
) -> usize {
    let n = inputs.n_materials;
    let pair_of = |i: usize, j: usize| {
        let (a, b) = (&inputs.motion[i], &inputs.motion[j]);
        &inputs.table[a.material as usize * n + b.material as usize]
    };
    if inputs.max_range > 0.0 {
        // Near within the largest range, but perhaps not within this pair's own.
        let mut within = LaneGroup::default();
        for k in 0..group.len {
            let (i, j, c) = (group.i[k], group.j[k], group.slot[k]);
            let (pa, pb) = (&inputs.pose[i], &inputs.pose[j]);
            let distance2 = (pb.position - pa.position).norm_squared();
            let sides = ((pa, &inputs.motion[i]), (pb, &inputs.motion[j]));
            if within_range(inputs.law, pair_of(i, j), sides.0, sides.1, distance2) {
                (within.i[within.len], within.j[within.len], within.slot[within.len]) = (i, j, c);
                within.len += 1;
            } else if state.active[c] {
                state.forget(inputs.cross_slot, c);
            }
        }
        if within.len == 0 {
            return 0;
        }
        // The empty lanes repeat the first pair, as the caller's do.
        for k in within.len..LANES {
            (within.i[k], within.j[k], within.slot[k]) = (within.i[0], within.j[0], within.slot[0]);
        }
        *group = within;
    }
    let pairs = std::array::from_fn(|k| pair_of(group.i[k], group.j[k]));
    let dynamics = L::USES_BODY_LEVER.then_some(inputs.dynamics);
    let kinematics =
        group_kinematics(arch, group, (inputs.pose, inputs.motion), dynamics, inputs.dt);
    // Copied lane by lane into place: built by `array::from_fn`, the array went through a
    // temporary that was read back wider than its lanes were written (a store-forwarding
    // stall per group).
    let mut lane_histories = [L::History::default(); LANES];
    for (history, &c) in lane_histories.iter_mut().zip(&group.slot) {
        *history = state.histories[c];
    }
    let forces = inputs.law.force_lanes(pairs, &kinematics, &mut lane_histories).to_array();
    for (k, f) in forces.iter().enumerate().take(group.len) {
        let c = group.slot[k];
        let sum = &mut sums[group.i[k] - first_sphere];
        sum.0 += f.force;
        sum.1 += f.torque_i;
        // Sphere j in this chunk takes its side here; one in a later chunk, whose sums this
        // pass does not own, finds it stored with the pair (`Incidence::j_list`).
        if let Some(sum) = sums.get_mut(group.j[k] - first_sphere) {
            sum.0 -= f.force;
            sum.1 += f.torque_j;
        } else {
            *state.jside_mut(inputs.cross_slot, c) = JSide { force: f.force, torque: f.torque_j };
        }
        state.active[c] = true;
        state.histories[c] = lane_histories[k];
    }
    group.len
}

/// A listed pair found within reach: its spheres and its slot in the per-pair arrays.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct NearPair {
    i: u32,
    j: u32,
    slot: u32,
}

/// The first sweep of [`pair_chunk_body`] over a chunk's listed pairs (`keys`, with their
/// touch flags `active`): writes the pairs within reach (of the largest range) to the front of
/// `near` and the pairs that touched and are now apart to the front of `apart` (their places
/// in `keys`), and returns both counts. Both buffers hold at least `keys.len()` entries.
///
/// One flat loop with no branch but its own: a loop per sphere i (three or four pairs each)
/// mispredicts its exit once a sphere, and near and apart follow no pattern the predictor could
/// learn, so every pair is written to the next slot of both lists and the counts grow only if.
/// (Written `!is_near && active[c]`, the compiler branched on `is_near`, mispredicting about a
/// third of the time; a forget flag kept a value with `black_box` went through memory every
/// pair.) Its own function, with what it reads passed in, so that the loop holds its values in
/// registers instead of reloading them from the enclosing pass's spills (VALIDATION E14).
#[inline(always)]
fn sweep_pairs(
    pose: &[SpherePose],
    keys: &[u64],
    active: &[bool],
    max_range: f64,
    (near, apart): (&mut [NearPair], &mut [u32]),
) -> (usize, usize) {
    let last = keys.len().saturating_sub(1);
    let (near, apart) = (&mut near[..keys.len()], &mut apart[..keys.len()]);
    let mut found = 0;
    let mut came_apart = 0;
    for (c, (&key, &was_active)) in keys.iter().zip(active).enumerate() {
        let (i, j) = split_key(key);
        let pa = &pose[i as usize];
        let pb = &pose[j as usize];
        let bound = pa.radius + pb.radius + max_range;
        let is_near = (pb.position - pa.position).norm_squared() < bound * bound;
        // (`found <= c <= last` always; the `min` spares a bounds check.)
        near[found.min(last)] = NearPair { i, j, slot: c as u32 };
        found += usize::from(is_near);
        apart[came_apart.min(last)] = c as u32;
        came_apart += usize::from(was_active & !is_near);
    }
    (found, came_apart)
}

/// Sphere–sphere forces of the pairs whose sphere *i* is in `spheres`, in key order: the i side
/// summed into `sums` (one entry per sphere of the chunk), the j side too when sphere j is in
/// the chunk, and stored with the pair when it is not. Returns the number of touching pairs.
///
/// Two sweeps. The first reads only the poses and keeps the pairs within reach (of the largest
/// range) in `pairs.near`; it is a short loop whose partner loads do not wait on each other, so
/// many are in flight at once (interleaved with the force evaluation, each group's hundreds of
/// instructions kept the next partner's load from starting early; the pass waited on them).
/// The second evaluates the near pairs [`LANES`] at a time ([`ContactLaw::force_lanes`]),
/// across spheres *i*, and adds each result to the sums in key order, as one at a time would,
/// so the sums do not depend on how the pairs fell into groups.
#[inline(always)]
fn pair_chunk_body<L: ContactLaw, A: LaneArch>(
    arch: A,
    inputs: &ForceInputs<'_, L>,
    spheres: std::ops::Range<usize>,
    pairs: PairSlices<'_, L::History>,
    sums: &mut [(Vector3<f64>, Vector3<f64>)],
) -> usize {
    let PairSlices { mut state, near, apart } = pairs;
    let pair0 = state.first;
    let first_sphere = spheres.start;
    let contacts = inputs.i_start[spheres.start] as usize..inputs.i_start[spheres.end] as usize;
    let local = contacts.start - pair0..contacts.end - pair0;
    // Grown, never cleared: the sweep writes every slot it then reads.
    let listed = contacts.len();
    if near.len() < listed {
        near.resize(listed, NearPair::default());
    }
    if apart.len() < listed {
        apart.resize(listed, 0);
    }
    let (found, came_apart) = sweep_pairs(
        inputs.pose,
        &inputs.keys[contacts],
        &state.active[local.clone()],
        inputs.max_range,
        (near.as_mut_slice(), apart.as_mut_slice()),
    );
    // The sweep counts the pairs from the chunk's first, the per-pair arrays from `pair0`.
    let offset = local.start;
    // Disjoint from the near pairs, so forgetting first changes nothing the evaluation reads.
    for &c in &apart[..came_apart] {
        state.forget(inputs.cross_slot, c as usize + offset);
    }
    // Zeroed up front: a sphere's sum receives j sides before its own pairs come.
    sums.fill((Vector3::zeros(), Vector3::zeros()));
    let mut touching = 0;
    for run in near[..found].chunks(LANES) {
        // A short group (the chunk's last) repeats its first pair in the empty lanes, whose
        // results are dropped. Built whole here, as values: copied after its lanes were
        // stored one by one, the group was read back wider than it was written, which the
        // store buffer cannot forward (a stall per group).
        let lane = |k: usize| run[if k < run.len() { k } else { 0 }];
        let mut group = LaneGroup {
            len: run.len(),
            i: std::array::from_fn(|k| lane(k).i as usize),
            j: std::array::from_fn(|k| lane(k).j as usize),
            slot: std::array::from_fn(|k| lane(k).slot as usize + offset),
        };
        touching += evaluate_group(arch, inputs, &mut group, &mut state, sums, first_sphere);
    }
    touching
}

/// Sphere–wall forces of the spheres in `spheres`, added to their `sums`; the contacts found are
/// pushed to `entries`, their histories looked up in last step's `old` (both in sphere order).
/// Returns the work done by moving walls (J) and the number of contacts.
#[inline(always)]
fn wall_chunk_body<L: ContactLaw>(
    inputs: &ForceInputs<'_, L>,
    spheres: std::ops::Range<usize>,
    old: &[WallEntry<L::History>],
    entries: &mut Vec<WallEntry<L::History>>,
    sums: &mut [(Vector3<f64>, Vector3<f64>)],
) -> (f64, usize) {
    let n = inputs.n_materials;
    let first = spheres.start;
    let mut found: Vec<WallContact> = Vec::new();
    let mut work = 0.0;
    let mut touching = 0;
    let mut cursor = 0;
    for s in spheres {
        let mut mask = inputs.masks[s];
        if mask == 0 {
            continue;
        }
        let p = &inputs.pose[s];
        let m = &inputs.motion[s];
        while cursor < old.len() && (old[cursor].sphere as usize) < s {
            cursor += 1;
        }
        let old_start = cursor;
        let (mut fs, mut ts) = sums[s - first];
        let listed = inputs.parts.range(s);
        let mut part_cursor = listed.start;
        while mask != 0 {
            let w = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            let wall = &inputs.walls[w];
            found.clear();
            let centre = Point3::from(p.position - wall.offset);
            let reach = p.radius + inputs.max_range;
            // A wall without parts has none listed and searches itself whole.
            let parts = inputs.parts.parts_of_wall(&listed, &mut part_cursor, w as u16);
            wall.shape.contacts_among(parts, &centre, reach, &mut found);
            for contact in &found {
                let mut history = old[old_start..]
                    .iter()
                    .take_while(|e| e.sphere as usize == s)
                    .find(|e| e.wall as usize == w && e.feature == contact.feature)
                    .map(|e| e.history)
                    .unwrap_or_default();
                let pair = &inputs.table[m.material as usize * n + wall.material as usize];
                let body_position = if L::USES_BODY_LEVER {
                    inputs.dynamics[m.body as usize].position
                } else {
                    Vector3::zeros()
                };
                if let Some(f) = wall_force(
                    inputs.law,
                    pair,
                    p,
                    m,
                    wall,
                    contact,
                    body_position,
                    inputs.dt,
                    &mut history,
                ) {
                    touching += 1;
                    if wall.velocity != Vector3::zeros() {
                        work += f.force.dot(&wall.velocity) * inputs.dt;
                    }
                    fs += f.force;
                    ts += f.torque_i;
                    entries.push(WallEntry {
                        sphere: s as u32,
                        wall: w as u16,
                        feature: contact.feature,
                        history,
                        force: f.force,
                        torque: f.torque_i,
                    });
                }
            }
        }
        sums[s - first] = (fs, ts);
    }
    (work, touching)
}

/// Adds to the sums of the spheres from `first_sphere` on the j sides that the force pass
/// left for them (`Incidence::j_list`: pairs whose sphere *i* is in an earlier chunk).
///
/// One short loop over all the task's spheres rather than one per body inside the kick, so that
/// many of these loads (written by other chunks, mostly out of the near caches) can be in flight
/// at once: inside the kick a profile put about a quarter of the pass's samples on them. Taking
/// them out did not make the pass measurably faster on one thread (VALIDATION E14): its other
/// loads then wait instead. The loop runs over the task's entries, not its spheres
/// ([`Incidence::j_sphere`](crate::neighbour::Incidence)), in the same order.
#[inline(always)]
fn gather_jsides(
    shared: &BodyPassInputs<'_>,
    first_sphere: usize,
    sums: &mut [(Vector3<f64>, Vector3<f64>)],
) {
    let (inc, jsides) = (shared.inc, shared.jsides);
    let entries =
        inc.j_start[first_sphere] as usize..inc.j_start[first_sphere + sums.len()] as usize;
    for (&s, &ci) in inc.j_sphere[entries.clone()].iter().zip(&inc.j_list[entries]) {
        // A pair that did not touch has a zero j side (`JSide::ZERO`, +0.0), and adding
        // it changes no bit: these sums start at +0.0, so they are never −0.0, and
        // x − 0.0 = x + 0.0 = x for every other x. Reading it costs less than the branch
        // on `active` (a third of listed pairs touch, which the predictor cannot learn).
        let f = &jsides[ci as usize];
        let (fs, ts) = &mut sums[s as usize - first_sphere];
        *fs -= f.force;
        *ts += f.torque;
    }
}

/// The second half kick of one body: its spheres' sums (j sides gathered), the torques of the
/// sums about the centre, gravity and the optional damping; returns the total. `pose` and
/// `sums` hold the spheres from `first_sphere` on.
#[inline(always)]
fn finish_body(
    shared: &BodyPassInputs<'_>,
    b: &BodyStatic,
    d: &mut BodyDynamics,
    pose: &[SpherePose],
    sums: &[(Vector3<f64>, Vector3<f64>)],
    first_sphere: usize,
) -> BodyLoad {
    let mut force = Vector3::zeros();
    let mut torque = Vector3::zeros();
    let first = b.first_sphere as usize;
    for s in first..first + b.sphere_count as usize {
        let (fs, ts) = sums[s - first_sphere];
        force += fs;
        torque += ts;
        if b.rotates {
            torque += (pose[s - first_sphere].position - d.position).cross(&fs);
        }
    }
    force += shared.gravity * b.mass;
    if shared.damping > 0.0 {
        force -= d.velocity * (shared.damping * b.mass);
        torque -= d.angular_momentum * shared.damping;
    }
    let half = 0.5 * shared.dt;
    d.velocity += force * (b.inverse_mass * half);
    d.angular_momentum += torque * half;
    BodyLoad { force, torque }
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

/// The Morton (Z-curve) code of cell `(x, y, z)`, 21 bits per coordinate.
fn morton(x: u64, y: u64, z: u64) -> u64 {
    fn spread(v: u64) -> u64 {
        let mut v = v & 0x1f_ffff;
        v = (v | v << 32) & 0x001f_0000_0000_ffff;
        v = (v | v << 16) & 0x001f_0000_ff00_00ff;
        v = (v | v << 8) & 0x100f_00f0_0f00_f00f;
        v = (v | v << 4) & 0x10c3_0c30_c30c_30c3;
        (v | v << 2) & 0x1249_2492_4924_9249
    }
    spread(x) | spread(y) << 1 | spread(z) << 2
}

/// Splits `slice` at the given absolute boundaries (`bounds[0]` is its start).
fn split_mut<'a, T>(mut slice: &'a mut [T], bounds: &[usize]) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(bounds.len().saturating_sub(1));
    for w in bounds.windows(2) {
        let (head, tail) = std::mem::take(&mut slice).split_at_mut(w[1] - w[0]);
        out.push(head);
        slice = tail;
    }
    out
}

fn min_bad(a: Option<(usize, bool)>, b: Option<(usize, bool)>) -> Option<(usize, bool)> {
    match (a, b) {
        (Some(x), Some(y)) => Some(if x.0 <= y.0 { x } else { y }),
        (x, None) => x,
        (None, y) => y,
    }
}

/// What the first half of a step (half kick, drift, sphere placement) found over some bodies.
#[derive(Clone, Copy, Debug)]
struct Advanced {
    /// The first offending body (global index, whether not finite rather than out of the
    /// domain).
    bad: Option<(usize, bool)>,
    /// The largest squared sphere displacement since the last neighbour build.
    max_disp2: f64,
    /// Whether some body's centre is below the sink (so that the step's end removes it).
    sunk: bool,
}

impl Advanced {
    /// Over no body.
    const NOTHING: Self = Self { bad: None, max_disp2: 0.0, sunk: false };

    /// Over both sets of bodies (independent of the order: the first bad body by index).
    fn merge(a: Self, b: Self) -> Self {
        Self {
            bad: min_bad(a.bad, b.bad),
            max_disp2: a.max_disp2.max(b.max_disp2),
            sunk: a.sunk || b.sunk,
        }
    }
}

/// What every task of a per-body pass reads.
struct BodyPassInputs<'a> {
    spheres: &'a [SphereStatic],
    refs: &'a [Vector3<f64>],
    inc: &'a Incidence,
    jsides: &'a [JSide],
    gravity: Vector3<f64>,
    damping: f64,
    dt: f64,
    domain: Domain,
    sink: f64,
    /// What the pass makes of each body.
    kind: BodyPassKind,
}

/// What a per-body pass makes of each body: the end of the step whose forces were just computed
/// (the j sides, the body's force sum and the second half kick), the start of the next step
/// (the first half kick, the drift and the sphere placement), or both, in that order.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum BodyPassKind {
    /// The start of a step: from the loads kept at the end of the last.
    Advance,
    /// The end of a step: the loads are kept for the next start.
    Finish,
    /// The end of one step and the start of the next, the loads handed over in registers.
    FinishAndAdvance,
}

impl BodyPassKind {
    /// Whether the pass ends the step whose forces were just computed.
    #[inline(always)]
    fn finishes(self) -> bool {
        matches!(self, Self::Finish | Self::FinishAndAdvance)
    }

    /// Whether the pass starts the next step.
    #[inline(always)]
    fn advances(self) -> bool {
        matches!(self, Self::Advance | Self::FinishAndAdvance)
    }
}

/// One task's bodies (from global index `first_body`) and their spheres (from `first_sphere`).
struct BodyTask<'a> {
    first_body: usize,
    first_sphere: usize,
    bodies: &'a [BodyStatic],
    dynamics: &'a mut [BodyDynamics],
    /// Read by an advance without a finish, written by a finish without an advance.
    loads: &'a mut [BodyLoad],
    pose: &'a mut [SpherePose],
    motion: &'a mut [SphereMotion],
    /// The spheres' force and torque sums of the force pass.
    sums: &'a mut [(Vector3<f64>, Vector3<f64>)],
}

/// The per-body pass over one task: for each body in turn, [`finish_body`] and then
/// [`advance_body`], as `shared` asks. A body reads only its own spheres' poses, which its own
/// advance then overwrites, so doing both for each body in turn gives the same bits as one pass
/// of each.
#[inline(always)]
fn body_chunk_body(shared: &BodyPassInputs<'_>, task: BodyTask<'_>) -> Advanced {
    let BodyTask { first_body, first_sphere, bodies, dynamics, loads, pose, motion, sums } = task;
    let (finishes, advances) = (shared.kind.finishes(), shared.kind.advances());
    if finishes {
        gather_jsides(shared, first_sphere, sums);
    }
    let mut found = Advanced::NOTHING;
    for (k, ((d, load), b)) in dynamics.iter_mut().zip(loads.iter_mut()).zip(bodies).enumerate() {
        if finishes && advances && !b.rotates {
            let at = Placement { index: first_body + k, first_sphere };
            finish_and_advance_sphere(shared, b, d, at, pose, motion, sums, &mut found);
            continue;
        }
        let current = if finishes {
            let fresh = finish_body(shared, b, d, pose, sums, first_sphere);
            if !advances {
                *load = fresh;
            }
            fresh
        } else {
            *load
        };
        if advances {
            let at = Placement { index: first_body + k, first_sphere };
            advance_body(shared, b, d, &current, at, pose, motion, &mut found);
        }
    }
    found
}

/// [`finish_body`] and then [`advance_body`] for a body of one sphere at its centre (one that
/// does not rotate), with the same operations in the same order, so the same bits: only what
/// such a body needs, with no loop over its spheres and no test of `rotates` inside, so that
/// fewer instructions per body leave room for more bodies in flight (the pass waits on each
/// body's chain of dependent additions from its force sum to its health check).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn finish_and_advance_sphere(
    shared: &BodyPassInputs<'_>,
    b: &BodyStatic,
    d: &mut BodyDynamics,
    at: Placement,
    pose: &mut [SpherePose],
    motion: &mut [SphereMotion],
    sums: &[(Vector3<f64>, Vector3<f64>)],
    found: &mut Advanced,
) {
    let s = b.first_sphere as usize - at.first_sphere;
    let (fs, ts) = sums[s];
    // `0 + x`, as the sum over a body's spheres starts (it differs from `x` for −0.0).
    let mut force = Vector3::zeros() + fs;
    let mut torque = Vector3::zeros() + ts;
    force += shared.gravity * b.mass;
    if shared.damping > 0.0 {
        force -= d.velocity * (shared.damping * b.mass);
        torque -= d.angular_momentum * shared.damping;
    }
    let dt = shared.dt;
    let half = 0.5 * dt;
    let kick = force * (b.inverse_mass * half);
    let turn = torque * half;
    d.velocity += kick;
    d.angular_momentum += turn;
    d.velocity += kick;
    d.angular_momentum += turn;
    d.position += d.velocity * dt;
    let omega = d.angular_momentum * b.inverse_moments.x;
    check_health(shared, d, at.index, found);
    let first = b.first_sphere as usize;
    place_centre_sphere(shared, d, omega, (first, at.first_sphere), (pose, motion), found);
}

/// The health check of a body just advanced, recorded in `found`: whether it sank, and the
/// first body not finite or out of the domain.
#[inline(always)]
fn check_health(shared: &BodyPassInputs<'_>, d: &BodyDynamics, index: usize, found: &mut Advanced) {
    found.sunk |= d.position.z < shared.sink;
    if found.bad.is_none() {
        // Any NaN or infinity makes the sum non-finite; three lanes, two adds deep, rather
        // than a chain of eight dependent additions per body.
        let lanes = d.position + d.velocity + d.angular_momentum;
        if !(lanes.x + lanes.y + lanes.z).is_finite() {
            found.bad = Some((index, true));
        } else if d.position.z >= shared.sink && !inside(&shared.domain, &d.position) {
            found.bad = Some((index, false));
        }
    }
}

/// Places the one sphere of a body at its centre (global sphere `first`; `pose` and `motion`
/// start at global sphere `first_sphere`) and records its displacement since the last build.
#[inline(always)]
fn place_centre_sphere(
    shared: &BodyPassInputs<'_>,
    d: &BodyDynamics,
    omega: Vector3<f64>,
    (first, first_sphere): (usize, usize),
    (pose, motion): (&mut [SpherePose], &mut [SphereMotion]),
    found: &mut Advanced,
) {
    let (p, m) = (&mut pose[first - first_sphere], &mut motion[first - first_sphere]);
    p.position = d.position;
    m.velocity = d.velocity;
    m.angular_velocity = omega;
    found.max_disp2 = found.max_disp2.max((p.position - shared.refs[first]).norm_squared());
}

/// Where a body sits in the arrays of a body task.
#[derive(Clone, Copy)]
struct Placement {
    /// The body's global index.
    index: usize,
    /// The global index of the task's first sphere (`pose` and `motion` start there).
    first_sphere: usize,
}

/// Half kick by `load`, drift, health check and sphere placement of one body, recorded in
/// `found`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn advance_body(
    shared: &BodyPassInputs<'_>,
    b: &BodyStatic,
    d: &mut BodyDynamics,
    load: &BodyLoad,
    at: Placement,
    pose: &mut [SpherePose],
    motion: &mut [SphereMotion],
    found: &mut Advanced,
) {
    let Placement { index, first_sphere } = at;
    let dt = shared.dt;
    let half = 0.5 * dt;
    let inv_m = b.inverse_mass;
    d.velocity += load.force * (inv_m * half);
    d.angular_momentum += load.torque * half;
    d.position += d.velocity * dt;
    if b.rotates {
        free_rotation(&mut d.orientation, &d.angular_momentum, &b.inverse_moments, dt);
    }
    let omega = d.angular_velocity(b);
    check_health(shared, d, index, found);
    let first = b.first_sphere as usize;
    if !b.rotates {
        // One sphere at the centre (`ParticleTemplate::is_single_sphere`): its static record,
        // 40 bytes, need not be read.
        place_centre_sphere(shared, d, omega, (first, first_sphere), (pose, motion), found);
        return;
    }
    for s in first..first + b.sphere_count as usize {
        let st = &shared.spheres[s];
        let (p, m) = (&mut pose[s - first_sphere], &mut motion[s - first_sphere]);
        if st.has_offset {
            let arm = d.orientation.transform_vector(&st.offset);
            p.position = d.position + arm;
            m.velocity = d.velocity + omega.cross(&arm);
        } else {
            p.position = d.position;
            m.velocity = d.velocity;
        }
        m.angular_velocity = omega;
        found.max_disp2 = found.max_disp2.max((p.position - shared.refs[s]).norm_squared());
    }
}

/// Adds the time since `clock` to `slot` and restarts the clock.
fn lap(clock: &mut std::time::Instant, slot: &mut f64) {
    let now = std::time::Instant::now();
    *slot += (now - *clock).as_secs_f64();
    *clock = now;
}

#[cfg(test)]
mod tests {
    use super::*;
    use dem_contact::{Composite, CoulombSpring, Epsd, HertzMindlin, NoCohesion};
    use dem_geometry::primitives::Plane;
    use rand::{Rng, SeedableRng};
    use rand_pcg::Pcg64;

    type Law = Composite<HertzMindlin, CoulombSpring, NoCohesion, Epsd>;

    /// 640 spheres of two sizes on a jittered lattice in a 40 mm box, moving at random: contacts
    /// (sphere–sphere and sphere–wall, with tangential and rolling springs) within a few steps,
    /// chunks of 256 spheres (three without doublets). With `doublets`, every second body is a
    /// clump of two small spheres instead of one small sphere, so that bodies have different
    /// sphere counts and a spatial sort moves the chunks' sphere boundaries.
    fn packed_world_of(sort_interval: u64, doublets: bool) -> World<Law> {
        let law = Composite::new(HertzMindlin, CoulombSpring, NoCohesion, Epsd::default());
        let material = Material {
            density: 1000.0,
            youngs_modulus: 5e6,
            poisson_ratio: 0.45,
            yield_strength: None,
        };
        let pair = PairCoefficients {
            restitution: 0.3,
            friction: 0.5,
            rolling_friction: 0.2,
            cohesion_energy_density: 0.0,
        };
        let second = if doublets {
            let sphere =
                |x: f64| dem_geometry::Sphere { centre: Vector3::new(x, 0.0, 0.0), radius: 0.0012 };
            let clump = dem_geometry::Clump::new(vec![sphere(-0.0012), sphere(0.0012)], 1000.0);
            ParticleTemplate::from_clump("doublet", &clump.unwrap(), 0).unwrap()
        } else {
            ParticleTemplate::sphere("small", 0.0015, 1000.0, 0).unwrap()
        };
        let templates = vec![ParticleTemplate::sphere("large", 0.0025, 1000.0, 0).unwrap(), second];
        let config = WorldConfig {
            skin: 0.0005,
            domain: Domain { min: Vector3::repeat(-0.1), max: Vector3::repeat(0.1) },
            sort_interval,
            chunk_spheres: 256,
            ..WorldConfig::default()
        };
        let mut world = World::new(
            law,
            vec![("grain".into(), material)],
            &[((0, 0), pair)],
            templates,
            &[0],
            config,
        )
        .unwrap();
        for (point, normal) in [
            (Point3::new(0.0, 0.0, 0.0), Vector3::z()),
            (Point3::new(-0.02, 0.0, 0.0), Vector3::x()),
            (Point3::new(0.02, 0.0, 0.0), -Vector3::x()),
            (Point3::new(0.0, -0.02, 0.0), Vector3::y()),
            (Point3::new(0.0, 0.02, 0.0), -Vector3::y()),
        ] {
            let plane = Plane::new(point, normal).unwrap();
            world.add_wall("wall", Box::new(plane), 0, Vector3::zeros()).unwrap();
        }
        let mut rng = Pcg64::seed_from_u64(3);
        // Inserted in random order, as a factory does.
        let mut cells: Vec<usize> = (0..640).collect();
        for k in (1..cells.len()).rev() {
            cells.swap(k, rng.random_range(0..=k));
        }
        for (k, cell) in cells.into_iter().enumerate() {
            let (x, y, z) = (cell % 8, (cell / 8) % 8, cell / 64);
            let jitter = Vector3::from_fn(|_, _| rng.random_range(-2e-4..2e-4));
            let position = Vector3::new(
                -0.0182 + 0.0052 * x as f64,
                -0.0182 + 0.0052 * y as f64,
                0.0026 + 0.0052 * z as f64,
            ) + jitter;
            let velocity = Vector3::from_fn(|_, _| rng.random_range(-0.1..0.1));
            let spin = Vector3::from_fn(|_, _| rng.random_range(-20.0..20.0));
            world
                .add_body(k % 2, 1.0, position, UnitQuaternion::identity(), velocity, spin)
                .unwrap();
        }
        world
    }

    fn packed_world(sort_interval: u64) -> World<Law> {
        packed_world_of(sort_interval, false)
    }

    /// Every body's (position, velocity, angular momentum), by id.
    fn states(world: &World<Law>) -> Vec<(u64, [Vector3<f64>; 3])> {
        let mut out: Vec<_> = world
            .bodies()
            .map(|b| (b.id(), [b.position(), b.velocity(), b.angular_momentum()]))
            .collect();
        out.sort_by_key(|s| s.0);
        out
    }

    /// Largest difference of position (m), velocity (m/s) and angular momentum (relative to the
    /// largest one) between two worlds with the same bodies.
    fn largest_difference(a: &World<Law>, b: &World<Law>) -> [f64; 3] {
        let (a, b) = (states(a), states(b));
        assert_eq!(a.len(), b.len());
        let l_max = a.iter().map(|s| s.1[2].norm()).fold(0.0, f64::max);
        let mut worst = [0.0f64; 3];
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.0, y.0);
            for (k, w) in worst.iter_mut().enumerate() {
                let scale = if k == 2 { l_max } else { 1.0 };
                *w = w.max((x.1[k] - y.1[k]).norm() / scale);
            }
        }
        worst
    }

    #[test]
    fn reversing_the_storage_order_changes_only_round_off() {
        let mut straight = packed_world(0);
        let mut reversed = packed_world(0);
        straight.run(2000).unwrap();
        reversed.run(2000).unwrap();
        assert!(straight.contacts() > 200, "the pack must be in contact: {}", straight.contacts());
        // Pairs pulled apart by the dashpot at the end of an impact touch with a zero (fresh)
        // history; after a re-ordering only the pairs with a history are marked.
        let fresh = <Law as ContactLaw>::History::default();
        let with_history = straight.histories.iter().filter(|h| **h != fresh).count();
        // Every pair turns round: every history goes through `swap_history`.
        let order: Vec<u32> = (0..reversed.body_count() as u32).rev().collect();
        reversed.rearrange(&order);
        assert_eq!(reversed.body(0).unwrap().id(), straight.body(639).unwrap().id());
        assert_eq!(reversed.active.iter().filter(|a| **a).count(), with_history);
        straight.run(50).unwrap();
        reversed.run(50).unwrap();
        assert_eq!(straight.contacts(), reversed.contacts());
        let [dx, dv, dl] = largest_difference(&straight, &reversed);
        // Summation order and the pair's i/j roles differ: round-off (1e-16 relative) grows
        // through 50 steps of stiff contacts, still orders of magnitude below any physics.
        assert!(dx < 1e-14 && dv < 1e-11 && dl < 1e-9, "Δx {dx:e} m, Δv {dv:e} m/s, ΔL {dl:e}");
    }

    #[test]
    fn spatial_sorting_changes_only_round_off_and_orders_the_bodies() {
        let mut plain = packed_world(0);
        let mut sorted = packed_world(1);
        // A short horizon: over thousands of steps of a dense pack round-off differences grow
        // exponentially (granular dynamics is chaotic) and any two summation orders part.
        plain.run(400).unwrap();
        sorted.run(400).unwrap();
        assert!(sorted.rebuilds() >= 3, "{} rebuilds", sorted.rebuilds());
        let [dx, dv, dl] = largest_difference(&plain, &sorted);
        assert!(dx < 1e-12 && dv < 1e-9 && dl < 1e-7, "Δx {dx:e} m, Δv {dv:e} m/s, ΔL {dl:e}");
        // Neighbours in space are neighbours in memory: the mean index distance of a listed
        // pair's spheres is far below that of the lattice order.
        let spread = |w: &World<Law>| {
            w.keys.iter().map(|&k| (k & 0xffff_ffff) - (k >> 32)).sum::<u64>() as f64
                / w.keys.len() as f64
        };
        assert!(
            spread(&sorted) < 0.5 * spread(&plain),
            "{} vs {}",
            spread(&sorted),
            spread(&plain)
        );
    }

    #[test]
    fn spatial_sorting_of_bodies_with_different_sphere_counts_keeps_every_wall_contact() {
        // Sorting bodies of one and two spheres moves the first sphere of every body chunk, so
        // the force pass after a sort must take the chunks' sphere ranges from the new order:
        // with the old ranges a sphere near a chunk border looks for its wall contacts in the
        // wrong chunk, restarts their tangential and rolling springs, and the runs part by far
        // more than round-off.
        let mut plain = packed_world_of(0, true);
        let mut sorted = packed_world_of(1, true);
        plain.run(400).unwrap();
        sorted.run(400).unwrap();
        assert!(sorted.rebuilds() >= 3, "{} rebuilds", sorted.rebuilds());
        let on_walls = |w: &World<Law>| w.wall_entries.iter().map(Vec::len).sum::<usize>();
        assert!(on_walls(&sorted) > 15, "{} wall contacts", on_walls(&sorted));
        assert_eq!(on_walls(&plain), on_walls(&sorted));
        let [dx, dv, dl] = largest_difference(&plain, &sorted);
        // The tolerance of the single-sphere sort test above: round-off only.
        assert!(dx < 1e-12 && dv < 1e-9 && dl < 1e-7, "Δx {dx:e} m, Δv {dv:e} m/s, ΔL {dl:e}");
    }

    #[test]
    fn sorted_runs_over_several_chunks_are_bit_identical_on_one_and_two_threads() {
        let run = |threads: usize| {
            crate::with_threads(threads, || {
                let mut world = packed_world(2);
                world.run(600).unwrap();
                assert!(world.rebuilds() > 4);
                state_bits(&world)
            })
            .unwrap()
        };
        assert_eq!(run(1), run(2));
    }

    /// Every body's id and the bits of its state.
    fn state_bits(world: &World<Law>) -> Vec<u64> {
        states(world)
            .into_iter()
            .flat_map(|(id, s)| {
                std::iter::once(id)
                    .chain(s.iter().flat_map(|v| v.iter().map(|x| x.to_bits())).collect::<Vec<_>>())
            })
            .collect()
    }

    #[test]
    fn a_run_gives_the_bits_of_as_many_single_steps_with_removals_and_energy_checks() {
        // `run` joins the end of one step and the start of the next in one pass, except where a
        // step ends with a removal or an energy check: both kinds of step occur here (small
        // spheres and doublets reaching the floor sink below 2.4 mm; a check every 7 steps).
        let make = || {
            let mut world = packed_world_of(2, true);
            world.config.sink_below = Some(0.0024);
            world.config.energy_check_interval = 7;
            // The jittered lattice starts with overlaps whose release is a jump by the check's
            // measure; only the checks' place in the step matters here.
            world.config.energy_jump_fraction = 100.0;
            world
        };
        let (mut batched, mut single) = (make(), make());
        batched.run(400).unwrap();
        for _ in 0..400 {
            single.step().unwrap();
        }
        assert!(batched.removed().0 > 0, "no body sank");
        assert_eq!(batched.removed(), single.removed());
        assert_eq!(state_bits(&batched), state_bits(&single));
        assert_eq!(batched.time().to_bits(), single.time().to_bits());
    }

    #[test]
    fn a_run_stops_at_the_energy_jump_that_as_many_single_steps_stop_at() {
        // The test above cannot see a check that `run` skips or makes on a half-finished state:
        // a check that passes changes no bit. Here the checks fail: the lattice's overlaps are
        // released as a jump, and a tight allowance makes that a blow-up. `run` must stop at the
        // same check, with the same energies to the bit, as single steps do (a skipped check
        // would let it run on), and report the energy of the finished step (a check made before
        // the step's second half kick would report another).
        let make = || {
            let mut world = packed_world_of(2, true);
            world.config.energy_check_interval = 7;
            world.config.energy_jump_fraction = 1e-3;
            world
        };
        let (mut batched, mut single) = (make(), make());
        let batched_error = batched.run(400).expect_err("the tight allowance must be exceeded");
        let single_error = (0..400)
            .find_map(|_| single.step().err())
            .expect("the tight allowance must be exceeded");
        let stopped = |e: &EngineError| match e {
            EngineError::BlowUp {
                step,
                kind: BlowUp::EnergyJump { before, after, allowed },
                ..
            } => (*step, before.to_bits(), after.to_bits(), allowed.to_bits()),
            other => panic!("not an energy jump: {other}"),
        };
        let (step, _, after, _) = stopped(&single_error);
        assert!(step.is_multiple_of(7), "stopped at step {step}, not at a check");
        assert_eq!(stopped(&batched_error), stopped(&single_error));
        assert_eq!(state_bits(&batched), state_bits(&single));
        // `step` is `run(1)`, so the two above share the check's place in the step. Against a
        // run without checks (a check changes no bit): the energy reported is that of the
        // finished step, and the world is left at its end.
        let mut unchecked = make();
        unchecked.config.energy_check_interval = 0;
        unchecked.run(step).unwrap();
        assert_eq!(after, unchecked.mechanical_energy().to_bits());
        assert_eq!(state_bits(&batched), state_bits(&unchecked));
    }
}

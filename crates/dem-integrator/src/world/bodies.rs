//! The per-body passes: the j sides gathered onto the spheres, the summation onto bodies and
//! the second half kick at the end of a step, the first half kick, drift, health check and
//! sphere placement at the start of the next, or both in one pass.

use dem_contact::ContactLaw;
use nalgebra::Vector3;
use rayon::prelude::*;

use super::pairs::best_instructions;
use super::state::{
    BodyDynamics, BodyLoad, BodyStatic, Domain, JSide, SphereMotion, SpherePose, SphereStatic,
};
use super::{World, split_mut};
use crate::neighbour::Incidence;
use crate::rotation::free_rotation;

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

impl<L: ContactLaw> World<L> {
    /// 1–2. Half kick, drift, health check and sphere placement, one pass per body task.
    pub(super) fn advance_pass(&mut self) -> Advanced {
        self.body_pass(BodyPassKind::Advance)
    }

    /// 5. The j sides, bodies and the second half kick, one pass per body task.
    pub(super) fn finish_pass(&mut self) {
        self.body_pass(BodyPassKind::Finish);
    }

    /// Step 5 of one step and steps 1–2 of the next in one pass ([`World::run`]).
    pub(super) fn finish_and_advance_pass(&mut self) -> Advanced {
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
}

best_instructions! {
    /// [`body_chunk_body`] compiled for the best instruction set.
    fn body_chunk<'a, 'b, 'c>(
        shared: &'a BodyPassInputs<'b>,
        task: BodyTask<'c>,
    ) -> Advanced = body_chunk_body;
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

fn min_bad(a: Option<(usize, bool)>, b: Option<(usize, bool)>) -> Option<(usize, bool)> {
    match (a, b) {
        (Some(x), Some(y)) => Some(if x.0 <= y.0 { x } else { y }),
        (x, None) => x,
        (None, y) => y,
    }
}

/// What the first half of a step (half kick, drift, sphere placement) found over some bodies.
#[derive(Clone, Copy, Debug)]
pub(super) struct Advanced {
    /// The first offending body (global index, whether not finite rather than out of the
    /// domain).
    pub(super) bad: Option<(usize, bool)>,
    /// The largest squared sphere displacement since the last neighbour build.
    pub(super) max_disp2: f64,
    /// Whether some body's centre is below the sink (so that the step's end removes it).
    pub(super) sunk: bool,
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

pub(super) fn inside(domain: &Domain, p: &Vector3<f64>) -> bool {
    (0..3).all(|k| p[k] >= domain.min[k] && p[k] <= domain.max[k])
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

//! The force pass ([`World::compute_forces`], one task per chunk) and its sphere–sphere
//! kernels: the sweep for the pairs within reach, the kinematics of a group of pairs in SIMD
//! lanes and their evaluation; and the dispatch to the best instruction set of this CPU.

use dem_contact::{
    BodyPair, BodyPairs, ContactLaw, KinematicsLanes, LANES, LaneArch, Lanes, Vector3s,
};
use nalgebra::Vector3;
use rayon::prelude::*;

use super::state::{BodyDynamics, JSide, SphereMotion, SpherePose, WallEntry};
use super::walls::wall_chunk_body;
use super::{World, WorldWall, split_mut};
#[cfg(doc)]
use crate::neighbour::Incidence;
use crate::neighbour::{self, split_key};
use crate::wall_parts::WallParts;

impl<L: ContactLaw> World<L> {
    /// Contact forces of every pair (i side summed into `sphere_sums`; the j side too when
    /// sphere j is in the same chunk, into `contact_forces` when it is not) and every
    /// sphere–wall contact. Returns the work done by moving walls
    /// on the particles over this step (J).
    ///
    /// The chunks' sphere ranges are taken here, after any rebuild: a rebuild may sort bodies of
    /// different sphere counts and so move them, and the wall contacts are grouped by the new
    /// chunks (revision 3 took them before the rebuild; VALIDATION E22).
    pub(super) fn compute_forces(&mut self) -> f64 {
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

/// What every chunk of the force pass reads.
pub(super) struct ForceInputs<'a, L: ContactLaw> {
    pub(super) law: &'a L,
    pub(super) table: &'a [L::Pair],
    pub(super) n_materials: usize,
    pub(super) dt: f64,
    pub(super) max_range: f64,
    pub(super) pose: &'a [SpherePose],
    pub(super) motion: &'a [SphereMotion],
    /// The bodies' poses, read only by a law whose rolling lever is the body's.
    pub(super) dynamics: &'a [BodyDynamics],
    keys: &'a [u64],
    i_start: &'a [u32],
    /// Each pair's place in the compact j-side store ([`Incidence::cross_slot`]).
    cross_slot: &'a [u32],
    pub(super) masks: &'a [u64],
    pub(super) parts: &'a WallParts,
    pub(super) walls: &'a [WorldWall],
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

pub(super) use best_instructions;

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

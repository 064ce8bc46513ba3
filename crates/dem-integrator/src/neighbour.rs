//! Neighbour search: a multi-level cell grid with a Verlet skin, and the sorted contact list.
//!
//! # Grid
//! Spheres are sorted into size levels, level `ℓ = ⌊log₂(r_max / r)⌋` (at most
//! [`MAX_LEVELS`]), and each level gets its own cell grid with cell size
//! `2 r_max,ℓ + skin + range`, `r_max,ℓ` the largest radius in the level. A sphere of level `a`
//! searches the 27 cells around it in the grids of levels `b ≤ a` (its own and the coarser ones):
//! every partner within `rᵢ + rⱼ + skin + range ≤ r_max,a + r_max,b + skin + range` is there.
//! Within a level only partners with a larger index are kept, across levels only the finer side
//! searches, so each pair is found once. With one grid sized for the largest spheres a 3:1 size
//! spread would put ~27 times more small spheres in each cell; the levels keep the candidate count
//! per sphere near that of a monodisperse packing from dilute flow to a dense pile. Each level's
//! grid spans only the bounding box of its spheres, and its cell count is capped near 8 per
//! sphere (cells grow if needed), so memory stays proportional to the number of spheres.
//!
//! # Contact list
//! A pair is the key `(i << 32) | j` with sphere indices `i < j`; the list is sorted by key. On a
//! rebuild the new sorted keys are merged with the old keys and their histories, so a contact
//! that survives a rebuild keeps its history. A rebuild is needed when any sphere has moved more
//! than half the skin since the last one (two spheres closing on each other then cannot have
//! crossed the skin), or a wall has moved more than half the skin.

use nalgebra::Vector3;
use rayon::prelude::*;

/// The largest number of size levels of the grid.
pub const MAX_LEVELS: usize = 4;

/// Spheres handled per parallel task when building the list (fixed, so the result does not depend
/// on the number of threads — it does not anyway, since keys are sorted afterwards).
const BUILD_CHUNK: usize = 512;

/// What the grid needs to know about a sphere.
#[derive(Clone, Copy, Debug)]
pub struct GridSphere {
    /// Centre (m).
    pub position: Vector3<f64>,
    /// Radius (m).
    pub radius: f64,
    /// The body it belongs to (spheres of one body never interact).
    pub body: u32,
}

/// Pair key of spheres `i < j`.
#[inline]
pub fn pair_key(i: u32, j: u32) -> u64 {
    let (a, b) = if i < j { (i, j) } else { (j, i) };
    (u64::from(a) << 32) | u64::from(b)
}

/// The two sphere indices of a key.
#[inline]
pub fn split_key(key: u64) -> (u32, u32) {
    ((key >> 32) as u32, (key & 0xffff_ffff) as u32)
}

struct Level {
    cell: f64,
    origin: Vector3<f64>,
    dims: [usize; 3],
    cell_start: Vec<u32>,
    members: Vec<u32>,
    /// The members' spheres, in the same (cell) order: the candidates of a row of cells are
    /// read in sequence rather than gathered from the sphere array.
    member_spheres: Vec<GridSphere>,
}

impl Level {
    /// The cell of `p`, clamped into the grid (a NaN coordinate gives cell 0).
    ///
    /// Truncation towards zero is the floor for every index it keeps: a negative quotient is
    /// clamped to 0 either way, and `as` saturates and sends NaN to 0. (`f64::floor` is a libm
    /// call in the portable build, three per sphere and level.)
    #[inline]
    fn coords(&self, p: &Vector3<f64>) -> [usize; 3] {
        let mut c = [0usize; 3];
        for k in 0..3 {
            let f = (p[k] - self.origin[k]) / self.cell;
            c[k] = (f as i64).clamp(0, self.dims[k] as i64 - 1) as usize;
        }
        c
    }

    #[inline]
    fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    fn build(spheres: &[GridSphere], ids: &[u32], cell: f64) -> Self {
        let unbounded = || (Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY));
        let (lo, hi) = ids
            .par_iter()
            .with_min_len(BUILD_CHUNK)
            .map(|&id| {
                let p = spheres[id as usize].position;
                (p, p)
            })
            .reduce(unbounded, |(lo, hi), (a, b)| (lo.inf(&a), hi.sup(&b)));
        let extent = hi - lo;
        let cap = (8 * ids.len()).max(64) as f64;
        let mut cell = cell;
        let count = |cell: f64| -> [usize; 3] {
            let mut d = [1usize; 3];
            for k in 0..3 {
                d[k] = ((extent[k] / cell).floor() as usize).saturating_add(1).max(1);
            }
            d
        };
        let mut dims = count(cell);
        while (dims[0] as f64) * (dims[1] as f64) * (dims[2] as f64) > cap {
            cell *= 1.25;
            dims = count(cell);
        }
        let mut level = Level {
            cell,
            origin: lo,
            dims,
            cell_start: vec![0; dims[0] * dims[1] * dims[2] + 1],
            members: vec![0; ids.len()],
            member_spheres: Vec::new(),
        };
        let cells: Vec<u32> = ids
            .par_iter()
            .with_min_len(BUILD_CHUNK)
            .map(|&id| level.index(level.coords(&spheres[id as usize].position)) as u32)
            .collect();
        for &c in &cells {
            level.cell_start[c as usize + 1] += 1;
        }
        for k in 1..level.cell_start.len() {
            level.cell_start[k] += level.cell_start[k - 1];
        }
        let mut fill = level.cell_start.clone();
        for (&id, &c) in ids.iter().zip(&cells) {
            level.members[fill[c as usize] as usize] = id;
            fill[c as usize] += 1;
        }
        level.member_spheres = level
            .members
            .par_iter()
            .with_min_len(BUILD_CHUNK)
            .map(|&id| spheres[id as usize])
            .collect();
        level
    }
}

/// Finds every pair of spheres of different bodies whose gap is below `margin` (skin plus the
/// largest interaction range), as sorted keys.
pub fn find_pairs(spheres: &[GridSphere], margin: f64) -> Vec<u64> {
    if spheres.len() < 2 {
        return Vec::new();
    }
    let r_max =
        spheres.par_iter().with_min_len(BUILD_CHUNK).map(|s| s.radius).reduce(|| 0.0, f64::max);
    // ℓ = ⌊log₂(r_max / r)⌋, capped, by halving: ℓ ≥ k exactly when r ≤ r_max / 2ᵏ (no libm
    // `log2` per sphere). Which level a sphere near a boundary falls in changes no pair found:
    // every level's cell fits its largest member, and a finer level's spheres are smaller than
    // any coarser level's.
    let level_of = |r: f64| -> u8 {
        let (mut level, mut bound) = (0, 0.5 * r_max);
        while level + 1 < MAX_LEVELS && r <= bound {
            (level, bound) = (level + 1, 0.5 * bound);
        }
        level as u8
    };
    let levels_of: Vec<u8> =
        spheres.par_iter().with_min_len(BUILD_CHUNK).map(|s| level_of(s.radius)).collect();
    let mut ids: Vec<Vec<u32>> = vec![Vec::new(); MAX_LEVELS];
    let mut level_r_max = [0.0f64; MAX_LEVELS];
    for (k, s) in spheres.iter().enumerate() {
        let l = levels_of[k] as usize;
        ids[l].push(k as u32);
        level_r_max[l] = level_r_max[l].max(s.radius);
    }
    let levels: Vec<Option<Level>> = (0..MAX_LEVELS)
        .map(|l| {
            (!ids[l].is_empty())
                .then(|| Level::build(spheres, &ids[l], 2.0 * level_r_max[l] + margin))
        })
        .collect();

    let chunks: Vec<Vec<u64>> = spheres
        .par_chunks(BUILD_CHUNK)
        .enumerate()
        .map(|(chunk, slice)| {
            let mut out = Vec::new();
            for (k, si) in slice.iter().enumerate() {
                let row_start = out.len();
                let i = (chunk * BUILD_CHUNK + k) as u32;
                let a = levels_of[i as usize] as usize;
                for (b, level) in levels.iter().enumerate().take(a + 1) {
                    let Some(level) = level else { continue };
                    let c = level.coords(&si.position);
                    let range = |x: usize, n: usize| x.saturating_sub(1)..=(x + 1).min(n - 1);
                    for z in range(c[2], level.dims[2]) {
                        for y in range(c[1], level.dims[1]) {
                            let row = (z * level.dims[1] + y) * level.dims[0];
                            let xs = range(c[0], level.dims[0]);
                            let start = level.cell_start[row + xs.start()] as usize;
                            let end = level.cell_start[row + xs.end() + 1] as usize;
                            let candidates = level.members[start..end]
                                .iter()
                                .zip(&level.member_spheres[start..end]);
                            for (&j, sj) in candidates {
                                if (b == a && j <= i) || sj.body == si.body {
                                    continue;
                                }
                                let cutoff = si.radius + sj.radius + margin;
                                if (sj.position - si.position).norm_squared() < cutoff * cutoff {
                                    out.push(pair_key(i, j));
                                }
                            }
                        }
                    }
                }
                out[row_start..].sort_unstable();
            }
            out
        })
        .collect();
    let mut keys: Vec<u64> = chunks.concat();
    // With one size level every key found by sphere i is (i, j > i), so the rows are already in
    // order; partners from coarser levels belong to other rows and need the global sort.
    if !keys.is_sorted() {
        keys.par_sort_unstable();
    }
    keys
}

/// Merges the new sorted keys with the old sorted keys and their histories: surviving pairs keep
/// their history, new pairs start from `H::default()`.
///
/// In parallel over fixed blocks of the new keys, each starting its walk through the old keys
/// where its first key would go: the result is the same on any number of threads (on two, the
/// serial merge kept the neighbour rebuild from scaling).
pub fn merge_histories<H: Copy + Default + Send + Sync>(
    old_keys: &[u64],
    old: &[H],
    new_keys: &[u64],
) -> Vec<H> {
    let mut out = vec![H::default(); new_keys.len()];
    out.par_chunks_mut(MERGE_BLOCK).zip(new_keys.par_chunks(MERGE_BLOCK)).for_each(
        |(out, new_keys)| {
            let mut k =
                new_keys.first().map_or(0, |&first| old_keys.partition_point(|&o| o < first));
            for (slot, &key) in out.iter_mut().zip(new_keys) {
                while k < old_keys.len() && old_keys[k] < key {
                    k += 1;
                }
                if k < old_keys.len() && old_keys[k] == key {
                    *slot = old[k];
                }
            }
        },
    );
    out
}

/// New keys per parallel task of [`merge_histories`].
const MERGE_BLOCK: usize = 4096;

/// For each sphere, where its contacts are: as sphere *i*, the contiguous range
/// `i_start[s]..i_start[s + 1]` of the sorted list; as sphere *j*, only for the pairs that cross
/// a chunk border, the entries `j_list[j_start[s]..j_start[s + 1]]`, ascending.
///
/// The j sides of crossing pairs are stored compactly, in key order: `cross_slot` gives each
/// pair's place there, and `cross_start[s]` the place of sphere `s`'s first crossing pair as
/// sphere *i*, so that a chunk's crossing pairs are one contiguous range
/// (`cross_start[first]..cross_start[end]`), which its force pass alone writes.
#[derive(Clone, Debug, Default)]
pub struct Incidence {
    /// Start of each sphere's contacts as sphere *i* (length spheres + 1).
    pub i_start: Vec<u32>,
    /// Start of each sphere's entries in `j_list` (length spheres + 1).
    pub j_start: Vec<u32>,
    /// Grouped by sphere *j*, the places (in the compact j-side store) of the contacts whose
    /// sphere *i* lies in an earlier chunk: the j sides that the summation must gather. A pair
    /// within one chunk needs no entry, since its chunk's pass adds both sides itself.
    pub j_list: Vec<u32>,
    /// The sphere *j* of each entry of `j_list`, so that the summation runs one flat loop over
    /// the entries rather than a loop per sphere (most have none, the rest one to three, and
    /// such short loops mispredict their exits).
    pub j_sphere: Vec<u32>,
    /// Each pair's place in the compact j-side store, or [`NOT_CROSSING`].
    pub cross_slot: Vec<u32>,
    /// The number of crossing pairs whose sphere *i* comes before each sphere (length
    /// spheres + 1).
    pub cross_start: Vec<u32>,
}

/// The [`Incidence::cross_slot`] of a pair within one chunk.
pub const NOT_CROSSING: u32 = u32::MAX;

impl Incidence {
    /// Builds the incidence of a sorted key list over the spheres split into chunks at
    /// `chunk_bounds` (the first sphere of each chunk, then the sphere count).
    pub fn build(keys: &[u64], chunk_bounds: &[usize]) -> Self {
        let spheres = chunk_bounds.last().copied().unwrap_or(0);
        // The first sphere of each sphere's chunk.
        let mut chunk_start = vec![0u32; spheres];
        for w in chunk_bounds.windows(2) {
            chunk_start[w[0]..w[1]].fill(w[0] as u32);
        }
        let crosses = |i: u32, j: u32| i < chunk_start[j as usize];
        let mut i_start = vec![0u32; spheres + 1];
        let mut j_start = vec![0u32; spheres + 1];
        let mut cross_start = vec![0u32; spheres + 1];
        let mut cross_slot = Vec::with_capacity(keys.len());
        let mut crossing = 0u32;
        for &key in keys {
            let (i, j) = split_key(key);
            i_start[i as usize + 1] += 1;
            if crosses(i, j) {
                j_start[j as usize + 1] += 1;
                cross_start[i as usize + 1] += 1;
                cross_slot.push(crossing);
                crossing += 1;
            } else {
                cross_slot.push(NOT_CROSSING);
            }
        }
        for s in 0..spheres {
            i_start[s + 1] += i_start[s];
            j_start[s + 1] += j_start[s];
            cross_start[s + 1] += cross_start[s];
        }
        let mut fill = j_start.clone();
        let mut j_list = vec![0u32; crossing as usize];
        let mut j_sphere = vec![0u32; crossing as usize];
        for (&key, &slot) in keys.iter().zip(&cross_slot) {
            if slot != NOT_CROSSING {
                let j = split_key(key).1;
                let entry = fill[j as usize] as usize;
                (j_list[entry], j_sphere[entry]) = (slot, j);
                fill[j as usize] += 1;
            }
        }
        Self { i_start, j_start, j_list, j_sphere, cross_slot, cross_start }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_pcg::Pcg64;

    fn brute(spheres: &[GridSphere], margin: f64) -> Vec<u64> {
        let mut keys = Vec::new();
        for i in 0..spheres.len() {
            for j in i + 1..spheres.len() {
                let (a, b) = (&spheres[i], &spheres[j]);
                let cut = a.radius + b.radius + margin;
                if a.body != b.body && (a.position - b.position).norm_squared() < cut * cut {
                    keys.push(pair_key(i as u32, j as u32));
                }
            }
        }
        keys
    }

    #[test]
    fn grid_finds_exactly_the_brute_force_pairs_with_a_size_spread() {
        let mut rng = Pcg64::seed_from_u64(7);
        for &(n, spread) in &[(400usize, 1.0f64), (600, 3.0), (300, 9.0)] {
            let spheres: Vec<GridSphere> = (0..n)
                .map(|k| GridSphere {
                    position: Vector3::new(
                        rng.random_range(0.0..0.05),
                        rng.random_range(0.0..0.05),
                        rng.random_range(0.0..0.1),
                    ),
                    radius: 0.001 * rng.random_range(1.0..spread.max(1.0 + 1e-9)),
                    body: (k / 3) as u32,
                })
                .collect();
            assert_eq!(
                find_pairs(&spheres, 0.0007),
                brute(&spheres, 0.0007),
                "n {n} spread {spread}"
            );
        }
    }

    #[test]
    fn merge_keeps_surviving_histories() {
        let old = [pair_key(0, 1), pair_key(0, 3), pair_key(2, 5)];
        let hist = [1, 2, 3];
        let new = [pair_key(0, 3), pair_key(1, 2), pair_key(2, 5), pair_key(4, 5)];
        assert_eq!(merge_histories(&old, &hist, &new), vec![2, 0, 3, 0]);
    }

    #[test]
    fn the_incidence_agrees_with_its_definition_pair_by_pair() {
        // Random sorted keys, chunked unevenly; the reference is the definition, pair by pair
        // in key order.
        let mut rng = Pcg64::seed_from_u64(11);
        let spheres = 6661;
        let mut keys: Vec<u64> = (0..40_000)
            .map(|_| {
                let i = rng.random_range(0..spheres as u32 - 1);
                let j = rng.random_range(i + 1..(i + 3000).min(spheres as u32));
                pair_key(i, j)
            })
            .collect();
        keys.sort_unstable();
        keys.dedup();
        for bounds in [vec![0, spheres], vec![0, 1000, 1024, 5000, spheres], vec![0, 1, spheres]] {
            let inc = Incidence::build(&keys, &bounds);
            let chunk_of = |s: usize| bounds.partition_point(|&b| b <= s) - 1;
            let mut slot = 0;
            let mut by_j: Vec<Vec<u32>> = vec![Vec::new(); spheres];
            for (k, &key) in keys.iter().enumerate() {
                let (i, j) = split_key(key);
                assert_eq!(
                    inc.i_start[i as usize] as usize,
                    keys.partition_point(|&o| o >> 32 < u64::from(i))
                );
                if chunk_of(i as usize) != chunk_of(j as usize) {
                    assert_eq!(inc.cross_slot[k], slot, "key {k}");
                    by_j[j as usize].push(slot);
                    slot += 1;
                } else {
                    assert_eq!(inc.cross_slot[k], NOT_CROSSING, "key {k}");
                }
            }
            // The crossing pairs among the first k keys, for every k.
            let crossing_before: Vec<u32> = std::iter::once(0)
                .chain(inc.cross_slot.iter().scan(0, |n, &c| {
                    *n += u32::from(c != NOT_CROSSING);
                    Some(*n)
                }))
                .collect();
            assert_eq!(inc.i_start[spheres] as usize, keys.len());
            assert_eq!(inc.cross_start[spheres], slot);
            for (s, expected) in by_j.iter().enumerate() {
                let entries = inc.j_start[s] as usize..inc.j_start[s + 1] as usize;
                assert_eq!(inc.j_list[entries.clone()], expected[..], "sphere {s}");
                assert!(inc.j_sphere[entries].iter().all(|&j| j as usize == s));
                let before = keys.partition_point(|&o| o >> 32 < s as u64);
                assert_eq!(inc.cross_start[s], crossing_before[before], "sphere {s}");
            }
        }
    }

    #[test]
    fn incidence_lists_every_contact_of_a_sphere_and_the_j_sides_across_chunks() {
        let keys = [pair_key(0, 1), pair_key(0, 2), pair_key(1, 2), pair_key(2, 3)];
        // One chunk: no j side to gather.
        let inc = Incidence::build(&keys, &[0, 4]);
        assert_eq!(inc.i_start, vec![0, 2, 3, 4, 4]);
        assert!(inc.j_list.is_empty());
        // Chunks {0, 1} and {2, 3}: the pairs (0, 2) and (1, 2) cross, (0, 1) and (2, 3) do not.
        let inc = Incidence::build(&keys, &[0, 2, 4]);
        assert_eq!(inc.j_start, vec![0, 0, 0, 2, 2]);
        assert_eq!(inc.cross_slot, vec![NOT_CROSSING, 0, 1, NOT_CROSSING]);
        assert_eq!(inc.cross_start, vec![0, 1, 2, 2, 2]);
        assert_eq!(&inc.j_list[inc.j_start[2] as usize..inc.j_start[3] as usize], &[0, 1]);
        assert_eq!(inc.j_list.len(), 2);
        assert_eq!(inc.j_sphere, vec![2, 2]);
    }
}

//! The neighbour-list rebuild (pairs, wall candidates, j sides), the spatial re-ordering of the
//! bodies and the removal of bodies below the sink, both made by re-laying the bodies out.

use dem_contact::ContactLaw;
use nalgebra::Vector3;
use rayon::prelude::*;

use super::World;
#[cfg(doc)]
use super::bodies::Advanced;
use super::build::chunk_bounds;
use super::state::{JSide, WallEntry, body_energy};
use crate::neighbour::{self, GridSphere, Incidence, split_key};
use crate::wall_parts::find_wall_candidates;

impl<L: ContactLaw> World<L> {
    /// Rebuilds the neighbour list and the wall candidates from the current positions.
    pub(super) fn rebuild(&mut self) {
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
    pub(super) fn remove_sunk(&mut self) {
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
    pub(super) fn rearrange(&mut self, order: &[u32]) {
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

//! Wall candidates kept between neighbour rebuilds: per sphere, the walls near it (a bit mask)
//! and, of the walls made of parts (a mesh's triangles, [`Wall::has_parts`](dem_geometry::Wall::has_parts)), the parts near it.
//!
//! At a rebuild every sphere lists the walls, and the parts of a mesh wall, with a point within
//! its radius plus the margin (skin + the laws' largest range). Until the next rebuild neither
//! the sphere nor any wall moves by more than half the skin from where it was then, so a part
//! that comes within a sphere's radius plus the range at a step is on its list. The step then
//! tests only the listed triangles ([`Wall::contacts_among`](dem_geometry::Wall::contacts_among)) instead of searching the mesh's
//! tree: the same contacts in the same order, because the list keeps the tree's order, which
//! does not depend on the reach (issue #32: the tree search was 31 % of the funnel deck's pour).
//!
//! The lists are derived data: a checkpoint does not store them. After a restart they are made
//! again at the restored positions with one skin more reach, which holds every part the stored
//! lists would have given (the spheres and walls are then at most a skin, relative to each
//! other, from where they were at the last rebuild, and move at most another skin before the
//! next); a longer list changes no contact.

use dem_geometry::{Aabb, WallContact};
use nalgebra::Point3;
use rayon::prelude::*;

use crate::world::{SpherePose, WorldWall};

/// Spheres per parallel task of the candidate search (results are concatenated in order).
const SPHERES_PER_TASK: usize = 1024;

/// Per sphere, the listed parts of the walls with parts, grouped by wall in ascending order.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct WallParts {
    /// Per sphere, where its entries begin (one more entry than spheres).
    start: Vec<u32>,
    /// Per entry, the wall's index.
    wall: Vec<u16>,
    /// Per entry, the part's index in its wall.
    part: Vec<u32>,
}

impl WallParts {
    /// Lists for no sphere.
    pub(crate) fn new() -> Self {
        Self { start: vec![0], wall: Vec::new(), part: Vec::new() }
    }

    /// Appends a sphere with an empty list (a new body; the next rebuild fills it).
    pub(crate) fn push_empty(&mut self) {
        self.start.push(self.part.len() as u32);
    }

    /// The entries of sphere `s` (empty for a sphere beyond the lists).
    #[inline(always)]
    pub(crate) fn range(&self, s: usize) -> std::ops::Range<usize> {
        match (self.start.get(s), self.start.get(s + 1)) {
            (Some(&a), Some(&b)) => a as usize..b as usize,
            _ => 0..0,
        }
    }

    /// The parts of wall `w` among sphere `s`'s entries from `*cursor` on (entries of lower
    /// walls are skipped); `*cursor` moves past them. Walls must be asked in ascending order.
    #[inline(always)]
    pub(crate) fn parts_of_wall(
        &self,
        entries: &std::ops::Range<usize>,
        cursor: &mut usize,
        w: u16,
    ) -> &[u32] {
        while *cursor < entries.end && self.wall[*cursor] < w {
            *cursor += 1;
        }
        let from = *cursor;
        while *cursor < entries.end && self.wall[*cursor] == w {
            *cursor += 1;
        }
        &self.part[from..*cursor]
    }

    /// The lists of spheres `order` (old indices, in their new order): after a reordering or a
    /// removal of bodies.
    pub(crate) fn permuted(&self, order: &[usize]) -> Self {
        let mut out = Self::new();
        for &s in order {
            let r = self.range(s);
            out.wall.extend_from_slice(&self.wall[r.clone()]);
            out.part.extend_from_slice(&self.part[r]);
            out.start.push(out.part.len() as u32);
        }
        out
    }
}

/// One parallel task's spheres: masks, entry counts, and the entries' walls and parts.
struct Piece {
    masks: Vec<u64>,
    counts: Vec<u32>,
    wall_of: Vec<u16>,
    parts: Vec<u32>,
}

/// Per sphere of `pose`, the walls with a point within its radius plus `margin` (bit `w` for
/// wall `w`) and the parts within that reach of the walls with parts. Each wall is queried at
/// the sphere's position less the wall's current offset.
pub(crate) fn find_wall_candidates(
    walls: &[WorldWall],
    pose: &[SpherePose],
    margin: f64,
) -> (Vec<u64>, WallParts) {
    let boxes: Vec<Aabb> = walls.iter().map(|w| w.shape.aabb()).collect();
    let pieces: Vec<Piece> = pose
        .par_chunks(SPHERES_PER_TASK)
        .map(|chunk| {
            let mut found: Vec<WallContact> = Vec::new();
            let mut masks = Vec::with_capacity(chunk.len());
            let mut counts = Vec::with_capacity(chunk.len());
            let (mut wall_of, mut parts) = (Vec::new(), Vec::new());
            for k in chunk {
                let mut mask = 0u64;
                let before = parts.len();
                let reach = k.radius + margin;
                for (w, wall) in walls.iter().enumerate() {
                    let p = k.position - wall.offset;
                    let bx = &boxes[w];
                    if (0..3).any(|a| p[a] < bx.min[a] - reach || p[a] > bx.max[a] + reach) {
                        continue;
                    }
                    let centre = Point3::from(p);
                    let near = if wall.shape.has_parts() {
                        let first = parts.len();
                        wall.shape.parts_within(&centre, reach, &mut parts);
                        wall_of.resize(parts.len(), w as u16);
                        parts.len() > first
                    } else {
                        found.clear();
                        wall.shape.contacts_within(&centre, reach, &mut found);
                        !found.is_empty()
                    };
                    if near {
                        mask |= 1 << w;
                    }
                }
                masks.push(mask);
                counts.push((parts.len() - before) as u32);
            }
            Piece { masks, counts, wall_of, parts }
        })
        .collect();
    let mut masks = Vec::with_capacity(pose.len());
    let mut lists = WallParts::new();
    for Piece { masks: m, counts, wall_of, parts } in pieces {
        masks.extend(m);
        let mut at = lists.part.len() as u32;
        for c in counts {
            at += c;
            lists.start.push(at);
        }
        lists.wall.extend(wall_of);
        lists.part.extend(parts);
    }
    (masks, lists)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_permutation_moves_each_spheres_list_whole() {
        let lists = WallParts {
            start: vec![0, 2, 2, 5],
            wall: vec![0, 1, 1, 1, 3],
            part: vec![7, 8, 9, 10, 11],
        };
        let p = lists.permuted(&[2, 0]);
        assert_eq!(p.start, vec![0, 3, 5]);
        assert_eq!(p.wall, vec![1, 1, 3, 0, 1]);
        assert_eq!(p.part, vec![9, 10, 11, 7, 8]);
        let r = p.range(0);
        let mut cursor = r.start;
        assert_eq!(p.parts_of_wall(&r, &mut cursor, 0), &[] as &[u32]);
        assert_eq!(p.parts_of_wall(&r, &mut cursor, 1), &[9, 10]);
        assert_eq!(p.parts_of_wall(&r, &mut cursor, 3), &[11]);
        assert_eq!(p.range(7), 0..0);
    }
}

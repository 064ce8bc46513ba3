//! The sphere–wall kernel of the force pass: each sphere's walls and wall parts searched, its
//! contacts' forces with their histories carried over, and the grouping of the wall contacts by
//! chunk.

use dem_contact::{BodyPair, ContactForce, ContactLaw, Kinematics};
use dem_geometry::WallContact;
use nalgebra::{Point3, Vector3};

use super::pairs::ForceInputs;
use super::state::{SphereMotion, SpherePose, WallEntry};
use super::{World, WorldWall};

impl<L: ContactLaw> World<L> {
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

/// Sphere–wall forces of the spheres in `spheres`, added to their `sums`; the contacts found are
/// pushed to `entries`, their histories looked up in last step's `old` (both in sphere order).
/// Returns the work done by moving walls (J) and the number of contacts.
#[inline(always)]
pub(super) fn wall_chunk_body<L: ContactLaw>(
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

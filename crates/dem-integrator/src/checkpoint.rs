//! Checkpoints: the complete dynamic state of a world, bit for bit.
//!
//! A checkpoint holds everything a step reads that is not rebuilt from the configuration: bodies,
//! spheres, the neighbour list with every contact's history, the sphere–wall contacts with theirs,
//! the positions at the last neighbour build, wall offsets, time, step and counters. A world built
//! again from the same scenario and given the checkpoint continues exactly as the original would:
//! same neighbour rebuild times, same summation order, same bits. The encoding is CBOR
//! (`ciborium`), which stores every `f64` exactly; contact histories go through
//! [`crate::history_codec`].

use std::io::{Read, Write};

use dem_contact::ContactLaw;
use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::EngineError;
use crate::history_codec;
use crate::neighbour::Incidence;
use crate::wall_parts::find_wall_candidates;
use crate::world::{
    BodyDynamics, BodyLoad, BodyStatic, SphereKin, SphereStatic, WallEntry, World, chunk_bounds,
};

const FORMAT: &str = "peanut-dem checkpoint v1";

/// A body's dynamic state as checkpoints store it (the format of v1: the world keeps it split
/// into [`BodyDynamics`] and [`BodyLoad`], and computes the angular velocity, which is written
/// for readers of the file and ignored on loading).
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
struct BodyRecord {
    position: Vector3<f64>,
    velocity: Vector3<f64>,
    angular_momentum: Vector3<f64>,
    orientation: UnitQuaternion<f64>,
    angular_velocity: Vector3<f64>,
    force: Vector3<f64>,
    torque: Vector3<f64>,
}

/// A sphere–wall contact without its history.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
struct WallMeta {
    sphere: u32,
    wall: u16,
    feature: u32,
    force: Vector3<f64>,
    torque: Vector3<f64>,
}

#[derive(Serialize)]
struct StateOut<'a> {
    format: &'static str,
    law: &'static str,
    dt: f64,
    materials: usize,
    templates: usize,
    time: f64,
    step: u64,
    next_id: u64,
    rebuilds: u64,
    removed: u64,
    removed_mass: f64,
    energy_reference: f64,
    energy_brought_in: f64,
    needs_rebuild: bool,
    walls: Vec<[Vector3<f64>; 3]>,
    bodies: &'a [BodyStatic],
    dynamics: Vec<BodyRecord>,
    spheres: &'a [SphereStatic],
    kin: Vec<SphereKin>,
    reference_positions: &'a [Vector3<f64>],
    wall_masks: &'a [u64],
    keys: &'a [u64],
    histories: Vec<f64>,
    wall_entries: Vec<Vec<WallMeta>>,
    wall_histories: Vec<f64>,
}

#[derive(Deserialize)]
struct StateIn {
    format: String,
    law: String,
    dt: f64,
    materials: usize,
    templates: usize,
    time: f64,
    step: u64,
    next_id: u64,
    rebuilds: u64,
    removed: u64,
    removed_mass: f64,
    energy_reference: f64,
    energy_brought_in: f64,
    needs_rebuild: bool,
    walls: Vec<[Vector3<f64>; 3]>,
    bodies: Vec<BodyStatic>,
    dynamics: Vec<BodyRecord>,
    spheres: Vec<SphereStatic>,
    kin: Vec<SphereKin>,
    reference_positions: Vec<Vector3<f64>>,
    wall_masks: Vec<u64>,
    keys: Vec<u64>,
    histories: Vec<f64>,
    wall_entries: Vec<Vec<WallMeta>>,
    wall_histories: Vec<f64>,
}

impl<L: ContactLaw> World<L>
where
    L::History: 'static,
{
    /// Writes the dynamic state (see the module docs).
    ///
    /// # Errors
    /// [`EngineError::Io`] when writing fails (`path` names the target for the message).
    pub fn write_checkpoint<W: Write>(&self, writer: W, path: &str) -> Result<(), EngineError> {
        let unsupported = || EngineError::Io {
            path: path.to_owned(),
            message: format!(
                "law `{}` keeps a contact history type that checkpoints do not know",
                self.law.name()
            ),
        };
        let histories = history_codec::encode(&self.histories).ok_or_else(unsupported)?;
        let flat: Vec<L::History> = self.wall_entries.iter().flatten().map(|e| e.history).collect();
        let wall_histories = history_codec::encode(&flat).ok_or_else(unsupported)?;
        let wall_entries = self
            .wall_entries
            .iter()
            .map(|chunk| {
                chunk
                    .iter()
                    .map(|e| WallMeta {
                        sphere: e.sphere,
                        wall: e.wall,
                        feature: e.feature,
                        force: e.force,
                        torque: e.torque,
                    })
                    .collect()
            })
            .collect();
        let state = StateOut {
            format: FORMAT,
            law: self.law.name(),
            dt: self.dt,
            materials: self.n_materials,
            templates: self.templates.len(),
            time: self.time,
            step: self.step,
            next_id: self.next_id,
            rebuilds: self.rebuilds,
            removed: self.removed,
            removed_mass: self.removed_mass,
            energy_reference: self.energy_reference,
            energy_brought_in: self.energy_brought_in,
            needs_rebuild: self.needs_rebuild,
            walls: self.walls.iter().map(|w| [w.velocity, w.offset, w.offset_at_build()]).collect(),
            bodies: &self.bodies,
            dynamics: self
                .bodies
                .iter()
                .zip(&self.dynamics)
                .zip(&self.loads)
                .map(|((b, d), l)| BodyRecord {
                    position: d.position,
                    velocity: d.velocity,
                    angular_momentum: d.angular_momentum,
                    orientation: d.orientation,
                    angular_velocity: d.angular_velocity(b),
                    force: l.force,
                    torque: l.torque,
                })
                .collect(),
            spheres: &self.spheres,
            kin: self.pose.iter().zip(&self.motion).map(|(p, m)| SphereKin::join(p, m)).collect(),
            reference_positions: &self.reference_positions,
            wall_masks: &self.wall_masks,
            keys: &self.keys,
            histories,
            wall_entries,
            wall_histories,
        };
        ciborium::into_writer(&state, writer)
            .map_err(|e| EngineError::Io { path: path.to_owned(), message: e.to_string() })
    }

    /// Replaces the dynamic state by a checkpoint written by [`World::write_checkpoint`] from a
    /// world built the same way (same law, time step, materials, templates and walls).
    ///
    /// # Errors
    /// [`EngineError::Io`] for an unreadable or inconsistent checkpoint, naming what differs.
    pub fn read_checkpoint<R: Read>(&mut self, reader: R, path: &str) -> Result<(), EngineError> {
        let bad = |message: String| EngineError::Io { path: path.to_owned(), message };
        let s: StateIn = ciborium::from_reader(reader)
            .map_err(|e| bad(crate::scenario::unreadable_checkpoint(&e, None)))?;
        if s.format != FORMAT {
            return Err(bad(format!("format `{}`, expected `{FORMAT}`", s.format)));
        }
        if s.law != self.law.name() {
            return Err(bad(format!(
                "written with law `{}`, this world uses `{}`",
                s.law,
                self.law.name()
            )));
        }
        if s.dt.to_bits() != self.dt.to_bits() {
            return Err(bad(format!("time step {:e} s, this world uses {:e} s", s.dt, self.dt)));
        }
        if s.materials != self.n_materials
            || s.templates != self.templates.len()
            || s.walls.len() != self.walls.len()
        {
            return Err(bad(format!(
                "{} materials, {} templates, {} walls; this world has {}, {}, {}",
                s.materials,
                s.templates,
                s.walls.len(),
                self.n_materials,
                self.templates.len(),
                self.walls.len()
            )));
        }
        let n_spheres = s.spheres.len();
        let consistent = s.dynamics.len() == s.bodies.len()
            && s.kin.len() == n_spheres
            && s.reference_positions.len() == n_spheres
            && s.wall_masks.len() == n_spheres
            && s.keys.windows(2).all(|w| w[0] < w[1])
            && s.keys.iter().all(|&k| {
                ((k >> 32) as usize) < n_spheres && ((k & 0xffff_ffff) as usize) < n_spheres
            })
            && s.bodies.iter().all(|b| {
                (b.template as usize) < self.templates.len()
                    && b.first_sphere as usize + b.sphere_count as usize <= n_spheres
            })
            && s.spheres.iter().all(|x| (x.body as usize) < s.bodies.len())
            && s.kin.iter().all(|k| {
                (k.material as usize) < self.n_materials && (k.body as usize) < s.bodies.len()
            })
            && s.wall_entries
                .iter()
                .flatten()
                .all(|e| (e.sphere as usize) < n_spheres && (e.wall as usize) < self.walls.len());
        if !consistent {
            return Err(bad("the checkpoint's arrays are inconsistent (corrupted file?)".into()));
        }
        let histories = history_codec::decode::<L::History>(&s.histories, s.keys.len())
            .ok_or_else(|| bad("contact histories do not match this world's law".into()))?;
        let wall_count: usize = s.wall_entries.iter().map(Vec::len).sum();
        let wall_histories = history_codec::decode::<L::History>(&s.wall_histories, wall_count)
            .ok_or_else(|| bad("wall-contact histories do not match this world's law".into()))?;
        let mut wall_histories = wall_histories.into_iter();
        // In sphere order, as the force pass wrote them; grouped again below by this engine's
        // chunks, which need not be those of the engine that wrote the file.
        let mut wall_entries = Vec::with_capacity(wall_count);
        for m in s.wall_entries.into_iter().flatten() {
            let history =
                wall_histories.next().ok_or_else(|| bad("wall histories ran out".into()))?;
            wall_entries.push(WallEntry {
                sphere: m.sphere,
                wall: m.wall,
                feature: m.feature,
                history,
                force: m.force,
                torque: m.torque,
            });
        }
        for (w, [velocity, offset, at_build]) in self.walls.iter_mut().zip(s.walls) {
            w.velocity = velocity;
            w.offset = offset;
            w.set_offset_at_build(at_build);
        }
        self.time = s.time;
        self.step = s.step;
        self.next_id = s.next_id;
        self.rebuilds = s.rebuilds;
        self.removed = s.removed;
        self.removed_mass = s.removed_mass;
        self.energy_reference = s.energy_reference;
        self.energy_brought_in = s.energy_brought_in;
        self.needs_rebuild = s.needs_rebuild;
        self.bodies = s.bodies;
        for b in &mut self.bodies {
            b.inverse_mass = 1.0 / b.mass;
        }
        (self.dynamics, self.loads) = s
            .dynamics
            .iter()
            .map(|r| {
                let d = BodyDynamics {
                    position: r.position,
                    velocity: r.velocity,
                    angular_momentum: r.angular_momentum,
                    orientation: r.orientation,
                };
                (d, BodyLoad { force: r.force, torque: r.torque })
            })
            .unzip();
        self.spheres = s.spheres;
        (self.pose, self.motion) = s.kin.iter().map(SphereKin::split).unzip();
        self.reference_positions = s.reference_positions;
        self.wall_masks = s.wall_masks;
        self.keys = s.keys;
        self.chunks = chunk_bounds(&self.bodies, self.config.chunk_spheres);
        self.incidence = Incidence::build(&self.keys, &self.chunk_sphere_bounds());
        self.histories = histories;
        self.clear_j_sides();
        self.wall_entries = self.group_wall_entries(wall_entries);
        // Derived lists, made again with one skin more reach (see `crate::wall_parts`).
        let margin = 2.0 * self.config.skin + self.max_range;
        self.wall_parts = find_wall_candidates(&self.walls, &self.pose, margin).1;
        Ok(())
    }
}

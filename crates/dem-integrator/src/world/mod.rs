//! The world: bodies, spheres, walls, contacts and the time step (see the crate docs for the step).
//!
//! The code is split by stage: `state` holds the configuration and the per-body and
//! per-sphere records, `build` makes a world and adds walls and bodies to it, `step` runs the
//! time step and orders its passes, `bodies` the per-body passes (the kicks, the drift and the
//! summation onto bodies), `pairs` the force pass and its sphere–sphere kernels, `walls` the
//! sphere–wall kernel, `rebuild` the neighbour-list rebuild and the re-ordering of the bodies,
//! and `query` what the world tells its callers.

use dem_contact::ContactLaw;
use dem_geometry::Wall;
use nalgebra::Vector3;

use crate::neighbour::Incidence;
use crate::template::ParticleTemplate;
use crate::wall_parts::WallParts;

mod bodies;
mod build;
mod pairs;
mod query;
mod rebuild;
mod state;
mod step;
#[cfg(test)]
mod tests;
mod walls;

pub(crate) use build::chunk_bounds;
use pairs::PairScratch;
pub use query::{BodyView, SphereView};
pub use state::{BlowUp, BodyId, Domain, PhaseTimings, WorldConfig};
pub(crate) use state::{
    BodyDynamics, BodyLoad, BodyStatic, SphereKin, SpherePose, SphereStatic, WallEntry,
};
use state::{JSide, SphereMotion};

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

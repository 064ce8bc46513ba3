//! Walls: anything a sphere can touch that is not a particle.

use nalgebra::{Point3, Unit, Vector3};

/// An axis-aligned bounding box (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Lower corner.
    pub min: Point3<f64>,
    /// Upper corner.
    pub max: Point3<f64>,
}

/// One point of a wall near a sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallContact {
    /// The closest point of the wall feature (m).
    pub point: Point3<f64>,
    /// Unit normal from the wall point towards the sphere centre.
    pub normal: Unit<Vector3<f64>>,
    /// Distance from the sphere centre to the wall point along `normal` (m); negative when the
    /// centre is behind a one-sided surface (a half-space).
    pub distance: f64,
    /// A stable identifier of the wall feature touched (face, edge, primitive part), so that the
    /// engine can keep contact history per feature.
    pub feature: u32,
}

/// A wall shape in its own (world) frame. A moving wall is queried at `p - offset`.
pub trait Wall: Send + Sync + std::fmt::Debug {
    /// Pushes every wall feature within `reach` of `centre` (distance ≤ reach) into `out`.
    /// Features that share a closest point (a mesh edge seen from two faces) appear once, and a
    /// mesh leaves out edge and vertex features whose touch a nearer face or edge already
    /// reports (see [`crate::mesh`]), so that one touch is one contact. Implementations push
    /// into `out` and allocate nothing else; `out` is not cleared.
    fn contacts_within(&self, centre: &Point3<f64>, reach: f64, out: &mut Vec<WallContact>);

    /// Whether the wall is made of parts that [`Wall::parts_within`] lists (the triangles of a
    /// mesh), so that an engine can keep, per sphere and between two neighbour rebuilds, the few
    /// parts worth testing instead of searching the whole wall every step. Default: no.
    fn has_parts(&self) -> bool {
        false
    }

    /// Pushes into `out` the parts (indices, in a fixed order that does not depend on `reach`)
    /// with a point within `reach` of `centre`. A wall without parts pushes nothing (default).
    fn parts_within(&self, centre: &Point3<f64>, reach: f64, out: &mut Vec<u32>) {
        let _ = (centre, reach, out);
    }

    /// The contacts [`Wall::contacts_within`] finds, tested only on `parts`: the same contacts,
    /// in the same order, whenever `parts` holds every part within `reach` of `centre` in the
    /// order [`Wall::parts_within`] lists them (any list it made with a reach at least this one
    /// plus the distance the centre moved since). A wall without parts ignores `parts` and
    /// searches itself whole (default).
    fn contacts_among(
        &self,
        parts: &[u32],
        centre: &Point3<f64>,
        reach: f64,
        out: &mut Vec<WallContact>,
    ) {
        let _ = parts;
        self.contacts_within(centre, reach, out);
    }

    /// A box enclosing the wall, for the broad phase (infinite for an unbounded plane).
    fn aabb(&self) -> Aabb;

    /// The wall's surface as triangles, for viewing (ParaView), with `segments` around round
    /// shapes; `None` for a wall without a finite surface, such as a plane, which is the default.
    fn surface(&self, segments: usize) -> Option<crate::mesh::TriangleMesh> {
        let _ = segments;
        None
    }
}

//! Analytic walls: plane (half-space), disc, open cylinder, open cone frustum, box.
//!
//! Each primitive answers [`Wall::contacts_within`] in closed form without allocating:
//!
//! - **Plane**: one-sided half-space `{x : (x − p)·n ≥ 0}` is the free side. Signed distance
//!   `δ = (c − p)·n`; it is reported whenever `δ ≤ reach`, negative when the centre is behind.
//! - **Disc** (the plate, free edge, two-sided, zero thickness): with `h = (c − o)·n` and radial
//!   offset `ρ`, the closest point is the projection when `ρ ≤ R` (feature 0, normal `sign(h) n`),
//!   otherwise the rim point `o + R ρ̂` (feature 1).
//! - **Cylinder** (open lateral shell, two-sided): in the half-plane through the axis and the
//!   centre, the surface is the segment `ρ = R, 0 ≤ s ≤ H`; the closest point clamps the axial
//!   coordinate (feature 0 on the surface, 1 and 2 on the bottom and top rims).
//! - **Cone frustum** (open lateral shell, two-sided, the funnel): the surface is the segment
//!   from `(s, ρ) = (0, r₀)` to `(H, r₁)` in that half-plane; the closest point is the segment's
//!   closest point (features as for the cylinder). Rotational symmetry makes the 2-D answer the
//!   3-D one.
//! - **Box**: either a *container* (the six faces as inward half-spaces, features 0–5: −x, +x,
//!   −y, +y, −z, +z) or a *solid* obstacle (closest point by clamping; inside, the nearest face
//!   with a negative distance; the feature encodes the face, edge or corner region).
//!
//! Normals point from the wall towards the sphere centre. Where the centre lies exactly on the
//! surface or on an axis the direction is the surface normal or a fixed perpendicular.

use crate::GeometryError;
use crate::mesh::TriangleMesh;
use crate::wall::{Aabb, Wall, WallContact};
use nalgebra::{Point3, Unit, Vector3};
use std::f64::consts::TAU;
use std::sync::Arc;

/// Distance below which a direction is taken as undefined (m).
const TINY: f64 = 1e-300;

fn unit_or(v: Vector3<f64>, fallback: Unit<Vector3<f64>>) -> (Unit<Vector3<f64>>, f64) {
    let n = v.norm();
    if n > TINY { (Unit::new_unchecked(v / n), n) } else { (fallback, n) }
}

fn check_positive(parameter: &'static str, value: f64) -> Result<(), GeometryError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(GeometryError::Parameter {
            parameter,
            value,
            message: "must be positive and finite (m)".into(),
        })
    }
}

fn check_direction(
    parameter: &'static str,
    v: &Vector3<f64>,
) -> Result<Unit<Vector3<f64>>, GeometryError> {
    let n = v.norm();
    if n.is_finite() && n > TINY {
        Ok(Unit::new_normalize(*v))
    } else {
        Err(GeometryError::Parameter {
            parameter,
            value: n,
            message: "must be a non-zero finite direction".into(),
        })
    }
}

fn check_point(parameter: &'static str, p: &Point3<f64>) -> Result<(), GeometryError> {
    if p.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(GeometryError::Parameter {
            parameter,
            value: f64::NAN,
            message: "must be finite".into(),
        })
    }
}

/// A unit vector perpendicular to `a`.
fn perpendicular(a: &Unit<Vector3<f64>>) -> Unit<Vector3<f64>> {
    let helper = if a.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    Unit::new_normalize(a.cross(&helper))
}

/// A one-sided infinite plane: the free side is where `normal` points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// A point of the plane (m).
    pub point: Point3<f64>,
    /// Unit normal towards the free side.
    pub normal: Unit<Vector3<f64>>,
}

impl Plane {
    /// A plane through `point` with free side along `normal` (normalised here).
    pub fn new(point: Point3<f64>, normal: Vector3<f64>) -> Result<Self, GeometryError> {
        check_point("point", &point)?;
        Ok(Self { point, normal: check_direction("normal", &normal)? })
    }
}

impl Wall for Plane {
    fn contacts_within(&self, centre: &Point3<f64>, reach: f64, out: &mut Vec<WallContact>) {
        let distance = (centre - self.point).dot(&self.normal);
        if distance <= reach {
            out.push(WallContact {
                point: centre - self.normal.into_inner() * distance,
                normal: self.normal,
                distance,
                feature: 0,
            });
        }
    }

    /// Unbounded: the whole space (infinite bounds).
    fn aabb(&self) -> Aabb {
        Aabb {
            min: Point3::from(Vector3::repeat(f64::NEG_INFINITY)),
            max: Point3::from(Vector3::repeat(f64::INFINITY)),
        }
    }
}

/// A two-sided flat disc (a plate with a free edge).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disc {
    /// Centre (m).
    pub centre: Point3<f64>,
    /// Unit normal (the "upper" side; the disc is two-sided).
    pub normal: Unit<Vector3<f64>>,
    /// Radius (m).
    pub radius: f64,
}

impl Disc {
    /// A checked disc.
    pub fn new(
        centre: Point3<f64>,
        normal: Vector3<f64>,
        radius: f64,
    ) -> Result<Self, GeometryError> {
        check_point("centre", &centre)?;
        check_positive("radius", radius)?;
        Ok(Self { centre, normal: check_direction("normal", &normal)?, radius })
    }

    /// Triangulated as a fan of `segments` triangles.
    pub fn to_mesh(&self, segments: usize) -> Result<TriangleMesh, GeometryError> {
        let segments = segments.max(3);
        let u = perpendicular(&self.normal);
        let w = self.normal.cross(&u);
        let mut vertices = vec![self.centre];
        for k in 0..segments {
            let a = TAU * k as f64 / segments as f64;
            vertices.push(self.centre + (u.into_inner() * a.cos() + w * a.sin()) * self.radius);
        }
        let triangles =
            (0..segments).map(|k| [0, 1 + k as u32, 1 + ((k + 1) % segments) as u32]).collect();
        TriangleMesh::from_indexed(vertices, triangles)
    }
}

impl Wall for Disc {
    fn contacts_within(&self, centre: &Point3<f64>, reach: f64, out: &mut Vec<WallContact>) {
        let v = centre - self.centre;
        let h = v.dot(&self.normal);
        if h.abs() > reach {
            return;
        }
        let radial = v - self.normal.into_inner() * h;
        let rho = radial.norm();
        if rho <= self.radius {
            let normal = if h >= 0.0 { self.normal } else { -self.normal };
            out.push(WallContact {
                point: self.centre + radial,
                normal,
                distance: h.abs(),
                feature: 0,
            });
        } else {
            let point = self.centre + radial * (self.radius / rho);
            let (normal, distance) = unit_or(centre - point, Unit::new_unchecked(radial / rho));
            if distance <= reach {
                out.push(WallContact { point, normal, distance, feature: 1 });
            }
        }
    }

    fn aabb(&self) -> Aabb {
        let n = self.normal;
        let half = Vector3::new(
            (1.0 - n.x * n.x).max(0.0).sqrt(),
            (1.0 - n.y * n.y).max(0.0).sqrt(),
            (1.0 - n.z * n.z).max(0.0).sqrt(),
        ) * self.radius;
        Aabb { min: self.centre - half, max: self.centre + half }
    }

    fn surface(&self, segments: usize) -> Option<TriangleMesh> {
        self.to_mesh(segments).ok()
    }
}

/// Closest point of `(s, ρ)` on the segment from `(0, r0)` to `(h, r1)` in the half-plane, with
/// the feature (0 inside, 1 at the start, 2 at the end).
fn segment_closest(s: f64, rho: f64, r0: f64, r1: f64, h: f64) -> (f64, f64, u32) {
    let (ds, dr) = (h, r1 - r0);
    let t = ((s * ds + (rho - r0) * dr) / (ds * ds + dr * dr)).clamp(0.0, 1.0);
    let feature = if t <= 0.0 {
        1
    } else if t >= 1.0 {
        2
    } else {
        0
    };
    (t * ds, r0 + t * dr, feature)
}

/// An open, two-sided cone frustum (lateral surface only): radius `r0` at `base`, `r1` at
/// `base + height · axis`. A cylinder is the case `r0 = r1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConeFrustum {
    /// Centre of the first rim (m).
    pub base: Point3<f64>,
    /// Unit axis from the first rim to the second.
    pub axis: Unit<Vector3<f64>>,
    /// Radius at the base (m), ≥ 0.
    pub r0: f64,
    /// Radius at the other end (m), ≥ 0.
    pub r1: f64,
    /// Axial length (m), > 0.
    pub height: f64,
}

impl ConeFrustum {
    /// A checked frustum; at least one radius must be positive.
    pub fn new(
        base: Point3<f64>,
        axis: Vector3<f64>,
        r0: f64,
        r1: f64,
        height: f64,
    ) -> Result<Self, GeometryError> {
        check_point("base", &base)?;
        check_positive("height", height)?;
        for (name, r) in [("r0", r0), ("r1", r1)] {
            if !(r.is_finite() && r >= 0.0) {
                return Err(GeometryError::Parameter {
                    parameter: name,
                    value: r,
                    message: "must be non-negative and finite (m)".into(),
                });
            }
        }
        check_positive("r0 + r1", r0 + r1)?;
        Ok(Self { base, axis: check_direction("axis", &axis)?, r0, r1, height })
    }

    /// Triangulated with `segments` quads (two triangles each) around.
    pub fn to_mesh(&self, segments: usize) -> Result<TriangleMesh, GeometryError> {
        lateral_mesh(&self.base, &self.axis, self.r0, self.r1, self.height, segments)
    }
}

fn lateral_mesh(
    base: &Point3<f64>,
    axis: &Unit<Vector3<f64>>,
    r0: f64,
    r1: f64,
    height: f64,
    segments: usize,
) -> Result<TriangleMesh, GeometryError> {
    let segments = segments.max(3);
    let u = perpendicular(axis);
    let w = axis.cross(&u);
    let top = base + axis.into_inner() * height;
    let mut vertices = Vec::with_capacity(2 * segments);
    for k in 0..segments {
        let a = TAU * k as f64 / segments as f64;
        let dir = u.into_inner() * a.cos() + w * a.sin();
        vertices.push(base + dir * r0);
        vertices.push(top + dir * r1);
    }
    let mut triangles = Vec::with_capacity(2 * segments);
    for k in 0..segments {
        let next = (k + 1) % segments;
        let (b0, t0, b1, t1) =
            (2 * k as u32, 2 * k as u32 + 1, 2 * next as u32, 2 * next as u32 + 1);
        // Skip the collapsed triangles of a rim of radius 0 (a full cone).
        if r0 > 0.0 {
            triangles.push([b0, b1, t1]);
        }
        if r1 > 0.0 {
            triangles.push([b0, t1, t0]);
        }
    }
    TriangleMesh::from_indexed(vertices, triangles)
}

fn lateral_contact(
    frustum: &ConeFrustum,
    centre: &Point3<f64>,
    reach: f64,
    out: &mut Vec<WallContact>,
) {
    let ConeFrustum { base, axis, r0, r1, height } = *frustum;
    let v = centre - base;
    let s = v.dot(&axis);
    let radial = v - axis.into_inner() * s;
    let rho = radial.norm();
    let (qs, qr, feature) = segment_closest(s, rho, r0, r1, height);
    // The 2-D distance in the half-plane is the 3-D distance: reject before building vectors.
    let distance2 = (s - qs) * (s - qs) + (rho - qr) * (rho - qr);
    if distance2 > reach * reach {
        return;
    }
    let e = if rho > TINY { Unit::new_unchecked(radial / rho) } else { perpendicular(&axis) };
    let point = base + axis.into_inner() * qs + e.into_inner() * qr;
    let d = centre - point;
    let distance = d.norm();
    let normal = if distance > TINY {
        Unit::new_unchecked(d / distance)
    } else {
        // On the surface: the segment's normal in the half-plane, towards the centre's side.
        let outward = axis.into_inner() * (r0 - r1) + e.into_inner() * height;
        let side = if rho >= qr { 1.0 } else { -1.0 };
        Unit::new_normalize(outward * side)
    };
    out.push(WallContact { point, normal, distance, feature });
}

impl Wall for ConeFrustum {
    fn contacts_within(&self, centre: &Point3<f64>, reach: f64, out: &mut Vec<WallContact>) {
        lateral_contact(self, centre, reach, out);
    }

    fn aabb(&self) -> Aabb {
        rim_bounds(&self.base, &self.axis, self.r0, self.r1, self.height)
    }

    fn surface(&self, segments: usize) -> Option<TriangleMesh> {
        self.to_mesh(segments).ok()
    }
}

fn rim_bounds(
    base: &Point3<f64>,
    axis: &Unit<Vector3<f64>>,
    r0: f64,
    r1: f64,
    height: f64,
) -> Aabb {
    let spread = Vector3::new(
        (1.0 - axis.x * axis.x).max(0.0).sqrt(),
        (1.0 - axis.y * axis.y).max(0.0).sqrt(),
        (1.0 - axis.z * axis.z).max(0.0).sqrt(),
    );
    let top = base + axis.into_inner() * height;
    let (a0, a1) = (spread * r0, spread * r1);
    Aabb {
        min: Point3::from((base.coords - a0).inf(&(top.coords - a1))),
        max: Point3::from((base.coords + a0).sup(&(top.coords + a1))),
    }
}

/// An open, two-sided circular tube (lateral surface only).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cylinder {
    /// Centre of the first rim (m).
    pub base: Point3<f64>,
    /// Unit axis.
    pub axis: Unit<Vector3<f64>>,
    /// Radius (m).
    pub radius: f64,
    /// Axial length (m).
    pub length: f64,
}

impl Cylinder {
    /// A checked tube.
    pub fn new(
        base: Point3<f64>,
        axis: Vector3<f64>,
        radius: f64,
        length: f64,
    ) -> Result<Self, GeometryError> {
        check_point("base", &base)?;
        check_positive("radius", radius)?;
        check_positive("length", length)?;
        Ok(Self { base, axis: check_direction("axis", &axis)?, radius, length })
    }

    /// Triangulated with `segments` quads around.
    pub fn to_mesh(&self, segments: usize) -> Result<TriangleMesh, GeometryError> {
        lateral_mesh(&self.base, &self.axis, self.radius, self.radius, self.length, segments)
    }
}

impl Wall for Cylinder {
    fn contacts_within(&self, centre: &Point3<f64>, reach: f64, out: &mut Vec<WallContact>) {
        let as_frustum = ConeFrustum {
            base: self.base,
            axis: self.axis,
            r0: self.radius,
            r1: self.radius,
            height: self.length,
        };
        lateral_contact(&as_frustum, centre, reach, out);
    }

    fn aabb(&self) -> Aabb {
        rim_bounds(&self.base, &self.axis, self.radius, self.radius, self.length)
    }

    fn surface(&self, segments: usize) -> Option<TriangleMesh> {
        self.to_mesh(segments).ok()
    }
}

/// How a box wall acts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BoxMode {
    /// Spheres live inside; the faces are inward half-spaces.
    Container,
    /// Spheres live outside; the box is a solid obstacle.
    Solid,
}

/// An axis-aligned box wall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxWall {
    /// Lower corner (m).
    pub min: Point3<f64>,
    /// Upper corner (m).
    pub max: Point3<f64>,
    /// Container or obstacle.
    pub mode: BoxMode,
}

impl BoxWall {
    /// A checked box (`min < max` on every axis).
    pub fn new(min: Point3<f64>, max: Point3<f64>, mode: BoxMode) -> Result<Self, GeometryError> {
        check_point("min", &min)?;
        check_point("max", &max)?;
        for k in 0..3 {
            if max[k] <= min[k] {
                return Err(GeometryError::Parameter {
                    parameter: "max",
                    value: max[k],
                    message: format!("must exceed min {} on axis {k}", min[k]),
                });
            }
        }
        Ok(Self { min, max, mode })
    }

    /// The 12 triangles of the box surface.
    pub fn to_mesh(&self) -> Result<TriangleMesh, GeometryError> {
        let (a, b) = (self.min, self.max);
        let vertices = (0..8)
            .map(|i| {
                Point3::new(
                    if i & 1 == 0 { a.x } else { b.x },
                    if i & 2 == 0 { a.y } else { b.y },
                    if i & 4 == 0 { a.z } else { b.z },
                )
            })
            .collect();
        let faces: [[u32; 4]; 6] =
            [[0, 4, 6, 2], [1, 3, 7, 5], [0, 1, 5, 4], [2, 6, 7, 3], [0, 2, 3, 1], [4, 5, 7, 6]];
        let triangles =
            faces.iter().flat_map(|f| [[f[0], f[1], f[2]], [f[0], f[2], f[3]]]).collect();
        TriangleMesh::from_indexed(vertices, triangles)
    }
}

impl Wall for BoxWall {
    fn contacts_within(&self, centre: &Point3<f64>, reach: f64, out: &mut Vec<WallContact>) {
        match self.mode {
            BoxMode::Container => {
                for axis in 0..3 {
                    for (side, bound) in [(0u32, self.min[axis]), (1, self.max[axis])] {
                        let sign = if side == 0 { 1.0 } else { -1.0 };
                        let distance = (centre[axis] - bound) * sign;
                        if distance <= reach {
                            let mut n = Vector3::zeros();
                            n[axis] = sign;
                            let mut point = *centre;
                            point[axis] = bound;
                            out.push(WallContact {
                                point,
                                normal: Unit::new_unchecked(n),
                                distance,
                                feature: 2 * axis as u32 + side,
                            });
                        }
                    }
                }
            }
            BoxMode::Solid => {
                let mut point = *centre;
                let mut code = 0u32;
                for axis in 0..3 {
                    let region = if centre[axis] < self.min[axis] {
                        point[axis] = self.min[axis];
                        0
                    } else if centre[axis] > self.max[axis] {
                        point[axis] = self.max[axis];
                        2
                    } else {
                        1
                    };
                    code = code * 3 + region;
                }
                if code != 13 {
                    let d = centre - point;
                    let distance = d.norm();
                    if distance <= reach {
                        out.push(WallContact {
                            point,
                            normal: Unit::new_normalize(d),
                            distance,
                            feature: code,
                        });
                    }
                } else {
                    // Inside: the nearest face, with a negative distance.
                    let mut best = (f64::INFINITY, 0usize, 0.0);
                    for axis in 0..3 {
                        let below = centre[axis] - self.min[axis];
                        let above = self.max[axis] - centre[axis];
                        if below < best.0 {
                            best = (below, axis, -1.0);
                        }
                        if above < best.0 {
                            best = (above, axis, 1.0);
                        }
                    }
                    let (depth, axis, sign) = best;
                    let mut n = Vector3::zeros();
                    n[axis] = sign;
                    let mut point = *centre;
                    point[axis] = if sign < 0.0 { self.min[axis] } else { self.max[axis] };
                    let region = if sign < 0.0 { 0 } else { 2 };
                    let code =
                        (0..3).fold(0, |acc, k| acc * 3 + if k == axis { region } else { 1 });
                    out.push(WallContact {
                        point,
                        normal: Unit::new_unchecked(n),
                        distance: -depth,
                        feature: code,
                    });
                }
            }
        }
    }

    fn aabb(&self) -> Aabb {
        Aabb { min: self.min, max: self.max }
    }

    fn surface(&self, _segments: usize) -> Option<TriangleMesh> {
        self.to_mesh().ok()
    }
}

/// Any wall, for configurations read from files and for the rig: one `match` per query, no
/// dynamic dispatch.
#[derive(Clone, Debug)]
pub enum AnyWall {
    /// A half-space.
    Plane(Plane),
    /// A disc.
    Disc(Disc),
    /// An open tube.
    Cylinder(Cylinder),
    /// An open cone frustum.
    Cone(ConeFrustum),
    /// A box.
    Box(BoxWall),
    /// A triangle mesh (shared, meshes can be large).
    Mesh(Arc<TriangleMesh>),
}

impl Wall for AnyWall {
    fn contacts_within(&self, centre: &Point3<f64>, reach: f64, out: &mut Vec<WallContact>) {
        match self {
            AnyWall::Plane(w) => w.contacts_within(centre, reach, out),
            AnyWall::Disc(w) => w.contacts_within(centre, reach, out),
            AnyWall::Cylinder(w) => w.contacts_within(centre, reach, out),
            AnyWall::Cone(w) => w.contacts_within(centre, reach, out),
            AnyWall::Box(w) => w.contacts_within(centre, reach, out),
            AnyWall::Mesh(w) => w.contacts_within(centre, reach, out),
        }
    }

    fn aabb(&self) -> Aabb {
        match self {
            AnyWall::Plane(w) => w.aabb(),
            AnyWall::Disc(w) => w.aabb(),
            AnyWall::Cylinder(w) => w.aabb(),
            AnyWall::Cone(w) => w.aabb(),
            AnyWall::Box(w) => w.aabb(),
            AnyWall::Mesh(w) => w.aabb(),
        }
    }

    fn has_parts(&self) -> bool {
        matches!(self, AnyWall::Mesh(_))
    }

    fn parts_within(&self, centre: &Point3<f64>, reach: f64, out: &mut Vec<u32>) {
        if let AnyWall::Mesh(w) = self {
            w.parts_within(centre, reach, out);
        }
    }

    fn contacts_among(
        &self,
        parts: &[u32],
        centre: &Point3<f64>,
        reach: f64,
        out: &mut Vec<WallContact>,
    ) {
        match self {
            AnyWall::Mesh(w) => w.contacts_among(parts, centre, reach, out),
            _ => self.contacts_within(centre, reach, out),
        }
    }

    fn surface(&self, segments: usize) -> Option<TriangleMesh> {
        self.to_mesh(segments).ok()
    }
}

impl AnyWall {
    /// The wall as triangles (`segments` around round shapes); a plane has none and gives an
    /// error.
    pub fn to_mesh(&self, segments: usize) -> Result<TriangleMesh, GeometryError> {
        match self {
            AnyWall::Plane(_) => Err(GeometryError::Parameter {
                parameter: "wall",
                value: f64::INFINITY,
                message: "an infinite plane cannot be triangulated".into(),
            }),
            AnyWall::Disc(w) => w.to_mesh(segments),
            AnyWall::Cylinder(w) => w.to_mesh(segments),
            AnyWall::Cone(w) => w.to_mesh(segments),
            AnyWall::Box(w) => w.to_mesh(),
            AnyWall::Mesh(w) => Ok((**w).clone()),
        }
    }
}

//! Triangle-mesh walls: STL input/output, closest points, a bounding-volume hierarchy.
//!
//! # Closest point on a triangle
//!
//! The Voronoi-region method (Ericson, *Real-Time Collision Detection*, §5.1.5): with barycentric
//! tests on the edge vectors, the closest point of a triangle to `p` lies in the face interior,
//! on one of the three edges, or at one of the three vertices; the region is returned with the
//! point.
//!
//! # Features and duplicates
//!
//! Vertices are welded on exact coordinates, and every face, edge and vertex has a stable feature
//! id: faces `0..F`, edges `F..F+E`, vertices `F+E..`. A query keeps one contact per feature
//! (an edge seen from both faces is one contact). An edge or vertex contact is then dropped when
//! it repeats a touch another feature already accounts for:
//!
//! - an edge contact, when a face sharing the edge has a face-interior contact, or when the
//!   centre lies strictly over one of the two faces (`(c − q)·t > 0`, `t` the face's in-plane
//!   normal to the edge pointing into the face): moving from `q` into that face brings the
//!   surface closer, so that face reports a strictly closer feature;
//! - a vertex contact, when a face or edge containing the vertex has a contact, or when
//!   `(c − v)·(w − v) > 0` for a neighbour `w` (the edge `vw` holds a closer point).
//!
//! The region tests need no other contact and run as candidates are found; the "contains" tests
//! settle near ties afterwards among the few survivors. The nearest contact is never dropped,
//! concave creases keep both face contacts, and a convex solid meshed with split faces gives the
//! same single contact as the analytic solid.

//! # Acceleration
//!
//! A binary AABB tree over the triangles (median split on the longest axis of the centroids, ≤ 4
//! triangles per leaf), traversed with a fixed-size stack: a query allocates nothing and visits
//! O(log F) nodes plus the triangles near the sphere. An engine that keeps, per sphere, the
//! triangles near it between neighbour rebuilds ([`Wall::parts_within`], in the tree's order)
//! tests only those ([`Wall::contacts_among`]): the same contacts in the same order, with each
//! triangle's corners and normal read from one record.
//!
//! # Degenerate triangles
//!
//! Triangles with a non-finite coordinate or an area below `1e-12 ×` (longest edge)² are skipped
//! and counted ([`TriangleMesh::skipped_degenerate`], [`TriangleMesh::warnings`]).

use crate::GeometryError;
use crate::wall::{Aabb, Wall, WallContact};
use nalgebra::{Point3, Unit, Vector3};
use std::collections::HashMap;
use std::io::{Read, Seek, Write};

/// Region of a triangle holding the closest point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TriangleRegion {
    /// The face interior.
    Face,
    /// Edge `k` (from vertex k to vertex (k+1) mod 3).
    Edge(u8),
    /// Vertex `k`.
    Vertex(u8),
}

/// Closest point of triangle `(a, b, c)` to `p`, with its region.
pub fn closest_point_on_triangle(
    p: &Point3<f64>,
    a: &Point3<f64>,
    b: &Point3<f64>,
    c: &Point3<f64>,
) -> (Point3<f64>, TriangleRegion) {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (*a, TriangleRegion::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (*b, TriangleRegion::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, TriangleRegion::Edge(0));
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (*c, TriangleRegion::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, TriangleRegion::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, TriangleRegion::Edge(1));
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    (a + ab * v + ac * w, TriangleRegion::Face)
}

/// A triangle's corners and unit normal (the same numbers as `vertices` and `normals` hold).
#[derive(Clone, Copy, Debug)]
struct FaceRecord {
    corners: [Point3<f64>; 3],
    normal: Unit<Vector3<f64>>,
}

#[derive(Clone, Copy, Debug)]
struct Node {
    min: Point3<f64>,
    max: Point3<f64>,
    /// Leaf: first index into `order`; internal: index of the left child (right = left + 1).
    first: u32,
    /// Leaf: number of triangles (> 0); internal: 0.
    count: u32,
}

/// Maximum BVH depth; median splits keep the depth near log2(F), far below this.
const MAX_DEPTH: usize = 64;
const LEAF_SIZE: usize = 4;

/// A triangle mesh wall (two-sided: distances are non-negative).
#[derive(Clone, Debug)]
pub struct TriangleMesh {
    vertices: Vec<Point3<f64>>,
    triangles: Vec<[u32; 3]>,
    normals: Vec<Unit<Vector3<f64>>>,
    /// Each triangle's corners and unit normal in one record, so that a query reads one place
    /// per triangle instead of following three vertex indices (the per-sphere triangle lists
    /// of the engine test a few triangles each, and waited on those loads).
    faces: Vec<FaceRecord>,
    /// Edge ids of each triangle's edges (k → k+1).
    triangle_edges: Vec<[u32; 3]>,
    /// The two end vertices of each edge.
    edge_vertices: Vec<[u32; 2]>,
    /// The faces of each edge (`u32::MAX` where there is only one).
    edge_faces: Vec<[u32; 2]>,
    /// For each edge and each of its faces, the unit in-plane normal to the edge pointing into
    /// the face (zero where there is no face).
    edge_inward: Vec<[Vector3<f64>; 2]>,
    /// Start of each vertex's neighbour list in `neighbours` (length V + 1).
    neighbour_start: Vec<u32>,
    /// Vertices joined to each vertex by an edge.
    neighbours: Vec<u32>,
    nodes: Vec<Node>,
    order: Vec<u32>,
    bounds: Aabb,
    skipped_degenerate: usize,
}

fn is_degenerate(a: &Point3<f64>, b: &Point3<f64>, c: &Point3<f64>) -> bool {
    if !(a.iter().chain(b.iter()).chain(c.iter()).all(|v| v.is_finite())) {
        return true;
    }
    let longest = (b - a).norm_squared().max((c - b).norm_squared()).max((a - c).norm_squared());
    let doubled_area = (b - a).cross(&(c - a)).norm();
    longest == 0.0 || doubled_area <= 1e-12 * longest
}

impl TriangleMesh {
    /// A mesh from shared vertices and index triples. Degenerate triangles are skipped and
    /// counted; an index out of range or a mesh with no valid triangle is an error.
    pub fn from_indexed(
        vertices: Vec<Point3<f64>>,
        triangles: Vec<[u32; 3]>,
    ) -> Result<Self, GeometryError> {
        let mut kept = Vec::with_capacity(triangles.len());
        let mut skipped = 0;
        for (index, t) in triangles.iter().enumerate() {
            let mut corners = [Point3::origin(); 3];
            for k in 0..3 {
                corners[k] = *vertices.get(t[k] as usize).ok_or_else(|| {
                    GeometryError::InvalidMesh(format!(
                        "triangle {} refers to vertex {} of {}",
                        index + 1,
                        t[k],
                        vertices.len()
                    ))
                })?;
            }
            if is_degenerate(&corners[0], &corners[1], &corners[2]) {
                skipped += 1;
            } else {
                kept.push(*t);
            }
        }
        if kept.is_empty() {
            return Err(GeometryError::InvalidMesh(format!(
                "no valid triangle ({skipped} degenerate skipped)"
            )));
        }
        let normals: Vec<Unit<Vector3<f64>>> = kept
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| vertices[i as usize]);
                Unit::new_normalize((b - a).cross(&(c - a)))
            })
            .collect();
        let faces = kept
            .iter()
            .zip(&normals)
            .map(|(t, &normal)| FaceRecord { corners: t.map(|i| vertices[i as usize]), normal })
            .collect();
        let mut edge_ids: HashMap<(u32, u32), u32> = HashMap::new();
        let mut edge_vertices = Vec::new();
        let mut edge_faces: Vec<[u32; 2]> = Vec::new();
        let mut triangle_edges = Vec::with_capacity(kept.len());
        for (f, t) in kept.iter().enumerate() {
            let mut ids = [0u32; 3];
            for k in 0..3 {
                let (u, v) = (t[k], t[(k + 1) % 3]);
                let key = (u.min(v), u.max(v));
                let id = *edge_ids.entry(key).or_insert_with(|| {
                    edge_vertices.push([key.0, key.1]);
                    edge_faces.push([u32::MAX, u32::MAX]);
                    (edge_vertices.len() - 1) as u32
                });
                let slot = &mut edge_faces[id as usize];
                if slot[0] == u32::MAX {
                    slot[0] = f as u32;
                } else if slot[1] == u32::MAX {
                    slot[1] = f as u32;
                }
                ids[k] = id;
            }
            triangle_edges.push(ids);
        }
        let mut edge_inward = vec![[Vector3::zeros(); 2]; edge_vertices.len()];
        for (e, faces) in edge_faces.iter().enumerate() {
            let [u, v] = edge_vertices[e].map(|i| vertices[i as usize]);
            for (slot, &f) in faces.iter().enumerate() {
                if f == u32::MAX {
                    continue;
                }
                let t = kept[f as usize];
                let third = t
                    .iter()
                    .map(|&i| vertices[i as usize])
                    .find(|p| *p != u && *p != v)
                    .unwrap_or(u);
                let along = (v - u).normalize();
                let to_third = third - u;
                let inward = to_third - along * to_third.dot(&along);
                let norm = inward.norm();
                if norm > 0.0 {
                    edge_inward[e][slot] = inward / norm;
                }
            }
        }
        let mut degree = vec![0u32; vertices.len() + 1];
        for [u, v] in &edge_vertices {
            degree[*u as usize] += 1;
            degree[*v as usize] += 1;
        }
        let mut neighbour_start = Vec::with_capacity(vertices.len() + 1);
        let mut running = 0u32;
        for d in &degree[..vertices.len()] {
            neighbour_start.push(running);
            running += d;
        }
        neighbour_start.push(running);
        let mut fill = neighbour_start.clone();
        let mut neighbours = vec![0u32; running as usize];
        for [u, v] in &edge_vertices {
            neighbours[fill[*u as usize] as usize] = *v;
            fill[*u as usize] += 1;
            neighbours[fill[*v as usize] as usize] = *u;
            fill[*v as usize] += 1;
        }
        let mut mesh = Self {
            vertices,
            triangles: kept,
            normals,
            faces,
            triangle_edges,
            edge_vertices,
            edge_faces,
            edge_inward,
            neighbour_start,
            neighbours,
            nodes: Vec::new(),
            order: Vec::new(),
            bounds: Aabb { min: Point3::origin(), max: Point3::origin() },
            skipped_degenerate: skipped,
        };
        mesh.build_bvh();
        Ok(mesh)
    }

    /// A mesh from a triangle soup, welding vertices with identical coordinates.
    pub fn from_triangles(triangles: &[[Point3<f64>; 3]]) -> Result<Self, GeometryError> {
        let mut index: HashMap<[u64; 3], u32> = HashMap::new();
        let mut vertices = Vec::new();
        let mut indexed = Vec::with_capacity(triangles.len());
        for t in triangles {
            let mut ids = [0u32; 3];
            for k in 0..3 {
                // +0.0 and −0.0 are the same point.
                let key = [t[k].x, t[k].y, t[k].z].map(|v| (v + 0.0).to_bits());
                ids[k] = *index.entry(key).or_insert_with(|| {
                    vertices.push(t[k]);
                    (vertices.len() - 1) as u32
                });
            }
            indexed.push(ids);
        }
        Self::from_indexed(vertices, indexed)
    }

    /// Reads a binary or ASCII STL, multiplying coordinates by `scale` (0.001 for millimetres).
    /// `file` names the source in errors.
    pub fn read_stl<R: Read + Seek>(
        reader: &mut R,
        file: &str,
        scale: f64,
    ) -> Result<Self, GeometryError> {
        if !(scale.is_finite() && scale > 0.0) {
            return Err(GeometryError::Parameter {
                parameter: "scale",
                value: scale,
                message: "must be positive and finite".into(),
            });
        }
        let stl_error = |message: String| GeometryError::Stl { file: file.to_string(), message };
        let iterator = stl_io::create_stl_reader(reader)
            .map_err(|e| stl_error(format!("not a readable STL: {e}")))?;
        let declared = iterator.size_hint().1;
        let mut triangles = Vec::new();
        for (index, item) in iterator.enumerate() {
            let t = item.map_err(|e| {
                let of = declared.map_or(String::new(), |n| format!(" of {n} declared"));
                let truncated = if e.kind() == std::io::ErrorKind::UnexpectedEof {
                    "the file is truncated: "
                } else {
                    ""
                };
                stl_error(format!("triangle {}{of}: {truncated}{e}", index + 1))
            })?;
            triangles.push(t.vertices.map(|v| {
                Point3::new(v.0[0] as f64 * scale, v.0[1] as f64 * scale, v.0[2] as f64 * scale)
            }));
        }
        if triangles.is_empty() {
            return Err(stl_error("the file holds no triangles".into()));
        }
        Self::from_triangles(&triangles).map_err(|e| stl_error(e.to_string()))
    }

    /// Writes the mesh as binary STL (single precision, as the format is).
    pub fn write_stl_binary<W: Write>(&self, writer: &mut W) -> std::io::Result<()> {
        let triangles: Vec<stl_io::Triangle> = self.stl_triangles();
        stl_io::write_stl(writer, triangles.iter())
    }

    /// Writes the mesh as ASCII STL.
    pub fn write_stl_ascii<W: Write>(&self, writer: &mut W, name: &str) -> std::io::Result<()> {
        writeln!(writer, "solid {name}")?;
        for t in self.stl_triangles() {
            let n = t.normal.0;
            writeln!(writer, "  facet normal {:e} {:e} {:e}", n[0], n[1], n[2])?;
            writeln!(writer, "    outer loop")?;
            for v in t.vertices {
                writeln!(writer, "      vertex {:e} {:e} {:e}", v.0[0], v.0[1], v.0[2])?;
            }
            writeln!(writer, "    endloop")?;
            writeln!(writer, "  endfacet")?;
        }
        writeln!(writer, "endsolid {name}")
    }

    fn stl_triangles(&self) -> Vec<stl_io::Triangle> {
        self.triangles
            .iter()
            .zip(&self.normals)
            .map(|(t, n)| {
                let corner = |i: u32| {
                    let p = self.vertices[i as usize];
                    stl_io::Vertex::new([p.x as f32, p.y as f32, p.z as f32])
                };
                stl_io::Triangle {
                    normal: stl_io::Normal::new([n.x as f32, n.y as f32, n.z as f32]),
                    vertices: [corner(t[0]), corner(t[1]), corner(t[2])],
                }
            })
            .collect()
    }

    /// The triangles' corners.
    pub fn triangles(&self) -> impl ExactSizeIterator<Item = [Point3<f64>; 3]> + '_ {
        self.triangles.iter().map(|t| t.map(|i| self.vertices[i as usize]))
    }

    /// Number of triangles kept.
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    /// Whether there are no triangles (never true for a constructed mesh).
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// Number of degenerate triangles skipped while building.
    pub fn skipped_degenerate(&self) -> usize {
        self.skipped_degenerate
    }

    /// Human-readable warnings about the input (skipped triangles).
    pub fn warnings(&self) -> Vec<String> {
        if self.skipped_degenerate == 0 {
            Vec::new()
        } else {
            vec![format!(
                "skipped {} degenerate triangle(s) (zero area or non-finite corners)",
                self.skipped_degenerate
            )]
        }
    }

    /// Appends another mesh (feature ids of the result are renumbered).
    pub fn merged(meshes: &[TriangleMesh]) -> Result<Self, GeometryError> {
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        let mut skipped = 0;
        for m in meshes {
            let offset = vertices.len() as u32;
            vertices.extend_from_slice(&m.vertices);
            triangles.extend(m.triangles.iter().map(|t| t.map(|i| i + offset)));
            skipped += m.skipped_degenerate;
        }
        let mut mesh = Self::from_indexed(vertices, triangles)?;
        mesh.skipped_degenerate += skipped;
        Ok(mesh)
    }

    fn build_bvh(&mut self) {
        let n = self.triangles.len();
        self.order = (0..n as u32).collect();
        let centroids: Vec<Point3<f64>> = self
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.vertices[i as usize]);
                Point3::from((a.coords + b.coords + c.coords) / 3.0)
            })
            .collect();
        self.nodes.clear();
        self.nodes.push(Node { min: Point3::origin(), max: Point3::origin(), first: 0, count: 0 });
        // Iterative build: (node index, start, end).
        let mut work = vec![(0usize, 0usize, n)];
        while let Some((node, start, end)) = work.pop() {
            let (min, max) = self.range_bounds(start, end);
            if end - start <= LEAF_SIZE {
                self.nodes[node] =
                    Node { min, max, first: start as u32, count: (end - start) as u32 };
                continue;
            }
            let (mut cmin, mut cmax) =
                (Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY));
            for &t in &self.order[start..end] {
                cmin = cmin.inf(&centroids[t as usize].coords);
                cmax = cmax.sup(&centroids[t as usize].coords);
            }
            let extent = cmax - cmin;
            let axis = extent.imax();
            let mid = start + (end - start) / 2;
            self.order[start..end].select_nth_unstable_by(mid - start, |&x, &y| {
                centroids[x as usize][axis].total_cmp(&centroids[y as usize][axis])
            });
            let left = self.nodes.len();
            let placeholder = Node { min, max, first: 0, count: 0 };
            self.nodes.push(placeholder);
            self.nodes.push(placeholder);
            self.nodes[node] = Node { min, max, first: left as u32, count: 0 };
            work.push((left, start, mid));
            work.push((left + 1, mid, end));
        }
        self.bounds = Aabb { min: self.nodes[0].min, max: self.nodes[0].max };
    }

    fn range_bounds(&self, start: usize, end: usize) -> (Point3<f64>, Point3<f64>) {
        let mut min = Vector3::repeat(f64::INFINITY);
        let mut max = Vector3::repeat(f64::NEG_INFINITY);
        for &t in &self.order[start..end] {
            for &i in &self.triangles[t as usize] {
                let v = self.vertices[i as usize].coords;
                min = min.inf(&v);
                max = max.sup(&v);
            }
        }
        (Point3::from(min), Point3::from(max))
    }

    fn feature_of(&self, triangle: usize, region: TriangleRegion) -> u32 {
        let faces = self.triangles.len() as u32;
        let edges = self.edge_vertices.len() as u32;
        match region {
            TriangleRegion::Face => triangle as u32,
            TriangleRegion::Edge(k) => faces + self.triangle_edges[triangle][k as usize],
            TriangleRegion::Vertex(k) => faces + edges + self.triangles[triangle][k as usize],
        }
    }

    /// Whether an edge or vertex contact at `point` seen from `centre` lies outside its
    /// feature's Voronoi region over the whole mesh, so that an adjacent face or edge holds a
    /// strictly closer point (see the module docs). Independent of other contacts: O(degree).
    fn outside_voronoi_region(
        &self,
        feature: u32,
        centre: &Point3<f64>,
        point: &Point3<f64>,
    ) -> bool {
        let faces = self.triangles.len() as u32;
        let edges = self.edge_vertices.len() as u32;
        if feature < faces {
            return false;
        }
        let d = centre - point;
        let slack = 1e-9 * d.norm();
        if feature < faces + edges {
            let e = (feature - faces) as usize;
            return self.edge_inward[e].iter().any(|t| d.dot(t) > slack);
        }
        let vertex = (feature - faces - edges) as usize;
        let v = self.vertices[vertex];
        let range =
            self.neighbour_start[vertex] as usize..self.neighbour_start[vertex + 1] as usize;
        self.neighbours[range].iter().any(|&w| {
            let along = self.vertices[w as usize] - v;
            d.dot(&along) > slack * along.norm()
        })
    }

    /// Whether an edge or vertex contact repeats a contact of a face (or edge) containing it in
    /// `candidates`: the near-tie case the region test leaves open.
    fn repeats_a_containing_feature(&self, feature: u32, candidates: &[WallContact]) -> bool {
        let faces = self.triangles.len() as u32;
        let edges = self.edge_vertices.len() as u32;
        if feature < faces {
            return false;
        }
        if feature < faces + edges {
            let adjacent = self.edge_faces[(feature - faces) as usize];
            return candidates.iter().any(|o| o.feature < faces && adjacent.contains(&o.feature));
        }
        let vertex = feature - faces - edges;
        candidates.iter().any(|o| {
            if o.feature < faces {
                self.triangles[o.feature as usize].contains(&vertex)
            } else if o.feature < faces + edges {
                self.edge_vertices[(o.feature - faces) as usize].contains(&vertex)
            } else {
                false
            }
        })
    }
}

fn box_distance_squared(p: &Point3<f64>, min: &Point3<f64>, max: &Point3<f64>) -> f64 {
    let mut d2 = 0.0;
    for k in 0..3 {
        let excess = (min[k] - p[k]).max(p[k] - max[k]).max(0.0);
        d2 += excess * excess;
    }
    d2
}

impl TriangleMesh {
    /// Calls `visit` with every triangle in a leaf of the tree whose box lies within `reach` of
    /// `centre`, in the tree's depth-first order (the order does not depend on `reach`, so a
    /// smaller reach visits a subsequence of a larger one's triangles).
    #[inline(always)]
    fn for_each_triangle_near(
        &self,
        centre: &Point3<f64>,
        reach: f64,
        mut visit: impl FnMut(usize),
    ) {
        let reach2 = reach * reach;
        let mut stack = [0u32; MAX_DEPTH];
        let mut top = 1usize;
        while top > 0 {
            top -= 1;
            let node = self.nodes[stack[top] as usize];
            if box_distance_squared(centre, &node.min, &node.max) > reach2 {
                continue;
            }
            if node.count == 0 {
                if top + 2 <= MAX_DEPTH {
                    stack[top] = node.first;
                    stack[top + 1] = node.first + 1;
                    top += 2;
                }
                continue;
            }
            for &t in &self.order[node.first as usize..(node.first + node.count) as usize] {
                visit(t as usize);
            }
        }
    }

    /// The closest point of triangle `t` to `centre` and its region, if within `reach`.
    #[inline(always)]
    fn triangle_within(
        &self,
        t: usize,
        centre: &Point3<f64>,
        reach: f64,
    ) -> Option<(Point3<f64>, TriangleRegion, f64)> {
        let FaceRecord { corners: [a, b, c], normal } = self.faces[t];
        // Cheap exact rejection: farther from the triangle's plane than the reach.
        if (centre - a).dot(&normal).abs() > reach {
            return None;
        }
        let (point, region) = closest_point_on_triangle(centre, &a, &b, &c);
        let distance2 = (centre - point).norm_squared();
        (distance2 <= reach * reach).then_some((point, region, distance2))
    }

    /// Pushes the contact of triangle `t` with `centre`, if within `reach` and not one to drop at
    /// once (an edge or vertex outside its region, or a feature `out[start..]` already holds).
    #[inline(always)]
    fn push_contact_of_triangle(
        &self,
        t: usize,
        centre: &Point3<f64>,
        reach: f64,
        start: usize,
        out: &mut Vec<WallContact>,
    ) {
        let Some((point, region, distance2)) = self.triangle_within(t, centre, reach) else {
            return;
        };
        let feature = self.feature_of(t, region);
        if feature >= self.triangles.len() as u32 {
            // Edges and vertices: drop those outside their region at once, and keep one
            // contact per feature (faces are visited once each).
            if self.outside_voronoi_region(feature, centre, &point)
                || out[start..].iter().any(|o| o.feature == feature)
            {
                return;
            }
        }
        let distance = distance2.sqrt();
        let normal = if distance > 1e-300 {
            Unit::new_unchecked((centre - point) / distance)
        } else {
            self.normals[t]
        };
        out.push(WallContact { point, normal, distance, feature });
    }

    /// Settles near ties among the contacts `out[start..]`: drops an edge or vertex contact
    /// repeating a face (or edge) contact containing it. Face contacts are never dropped, so
    /// deciding on the list as it is compacted is safe.
    fn drop_near_ties(&self, start: usize, out: &mut Vec<WallContact>) {
        let faces = self.triangles.len() as u32;
        let mut write = start;
        for read in start..out.len() {
            let contact = out[read];
            let repeated = contact.feature >= faces
                && (self.repeats_a_containing_feature(contact.feature, &out[start..write])
                    || self.repeats_a_containing_feature(contact.feature, &out[read + 1..]));
            if !repeated {
                out[write] = contact;
                write += 1;
            }
        }
        out.truncate(write);
    }
}

impl Wall for TriangleMesh {
    fn contacts_within(&self, centre: &Point3<f64>, reach: f64, out: &mut Vec<WallContact>) {
        let start = out.len();
        self.for_each_triangle_near(centre, reach, |t| {
            self.push_contact_of_triangle(t, centre, reach, start, out)
        });
        self.drop_near_ties(start, out);
    }

    fn has_parts(&self) -> bool {
        true
    }

    fn parts_within(&self, centre: &Point3<f64>, reach: f64, out: &mut Vec<u32>) {
        self.for_each_triangle_near(centre, reach, |t| {
            if self.triangle_within(t, centre, reach).is_some() {
                out.push(t as u32);
            }
        });
    }

    fn contacts_among(
        &self,
        parts: &[u32],
        centre: &Point3<f64>,
        reach: f64,
        out: &mut Vec<WallContact>,
    ) {
        let start = out.len();
        for &t in parts {
            self.push_contact_of_triangle(t as usize, centre, reach, start, out);
        }
        self.drop_near_ties(start, out);
    }

    fn aabb(&self) -> Aabb {
        self.bounds
    }

    fn surface(&self, _segments: usize) -> Option<TriangleMesh> {
        Some(self.clone())
    }
}

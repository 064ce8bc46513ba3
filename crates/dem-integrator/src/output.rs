//! Writers: VTU snapshots, the rig's walls and a `.pvd` time series for ParaView, and the final
//! state as CSV.
//!
//! The sphere VTU file is an ASCII `UnstructuredGrid` of one vertex cell per sphere with point
//! data `velocity` (m/s), `spin` (the body's angular velocity, rad/s), `body_force` (the total
//! force on the sphere's body at the last evaluation, gravity included, N), `radius` (m),
//! `clump_id` (persistent body id) and `type` (template index); ParaView's Glyph filter with
//! `radius` as scale shows the spheres. The walls' VTU holds every wall with a finite surface as
//! triangles where it stands at the time (a moving wall at its offset), with cell data `wall`
//! (its index); an infinite plane has none. The `.pvd` collection lists each time step's files
//! with its simulated time, the spheres as part 0 and the walls as part 1, so that ParaView plays
//! a pour inside its rig. The CSV has the header `x,y,z,r,vx,vy,vz,body,type` (SI units), one row
//! per sphere, the input `dem-repose` renders silhouettes from.

use std::fmt::Write as _;
use std::path::Path;

use dem_contact::ContactLaw;
use nalgebra::Vector3;

use crate::world::SphereView;
use crate::{EngineError, World};

fn io_error(path: &Path, e: impl std::fmt::Display) -> EngineError {
    EngineError::Io { path: path.display().to_string(), message: e.to_string() }
}

/// Writes `text` to `path` through a temporary file and a rename, so that a reader (or a crash)
/// never sees half a file.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), EngineError> {
    let tmp = path.with_extension("partial");
    std::fs::write(&tmp, bytes).map_err(|e| io_error(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| io_error(path, e))
}

/// A per-sphere vector of the VTU file.
type SphereVector = fn(&SphereView) -> Vector3<f64>;

/// The spheres as VTU text (see the module docs).
pub fn vtu_string<L: ContactLaw>(world: &World<L>) -> String {
    let n = world.sphere_count();
    let mut s = String::with_capacity(200 + 120 * n);
    let _ = writeln!(s, "<?xml version=\"1.0\"?>");
    let _ = writeln!(
        s,
        "<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">"
    );
    let _ = writeln!(s, "<UnstructuredGrid><Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">");
    let _ = writeln!(
        s,
        "<Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">"
    );
    for sp in world.spheres() {
        let _ = writeln!(s, "{:e} {:e} {:e}", sp.position.x, sp.position.y, sp.position.z);
    }
    let _ = writeln!(s, "</DataArray></Points>");
    let _ = writeln!(s, "<Cells><DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">");
    for k in 0..n {
        let _ = write!(s, "{k} ");
    }
    let _ = writeln!(s, "</DataArray><DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">");
    for k in 1..=n {
        let _ = write!(s, "{k} ");
    }
    let _ = writeln!(s, "</DataArray><DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">");
    for _ in 0..n {
        s.push_str("1 ");
    }
    let _ = writeln!(s, "</DataArray></Cells>");
    let _ = writeln!(s, "<PointData Scalars=\"radius\" Vectors=\"velocity\">");
    let vectors: [(&str, SphereVector); 3] = [
        ("velocity", |sp| sp.velocity),
        ("spin", |sp| sp.angular_velocity),
        ("body_force", |sp| sp.body_force),
    ];
    for (k, (name, value)) in vectors.iter().enumerate() {
        let close = if k == 0 { "" } else { "</DataArray>" };
        let _ = writeln!(
            s,
            "{close}<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"3\" format=\"ascii\">"
        );
        for sp in world.spheres() {
            let v = value(&sp);
            let _ = writeln!(s, "{:e} {:e} {:e}", v.x, v.y, v.z);
        }
    }
    let _ =
        writeln!(s, "</DataArray><DataArray type=\"Float64\" Name=\"radius\" format=\"ascii\">");
    for sp in world.spheres() {
        let _ = write!(s, "{:e} ", sp.radius);
    }
    let _ =
        writeln!(s, "</DataArray><DataArray type=\"Int64\" Name=\"clump_id\" format=\"ascii\">");
    for sp in world.spheres() {
        let _ = write!(s, "{} ", sp.body_id);
    }
    let _ = writeln!(s, "</DataArray><DataArray type=\"Int32\" Name=\"type\" format=\"ascii\">");
    for sp in world.spheres() {
        let _ = write!(s, "{} ", sp.template);
    }
    let _ = writeln!(s, "</DataArray></PointData>");
    let _ = writeln!(s, "</Piece></UnstructuredGrid></VTKFile>");
    s
}

/// Writes a VTU snapshot.
///
/// # Errors
/// [`EngineError::Io`] naming the file.
pub fn write_vtu<L: ContactLaw>(world: &World<L>, path: &Path) -> Result<(), EngineError> {
    write_atomically(path, vtu_string(world).as_bytes())
}

/// Triangles around each round wall in the walls' VTU.
pub const WALL_SEGMENTS: usize = 64;

/// The walls as VTU text, where they stand now (see the module docs); `None` if no wall has a
/// finite surface.
pub fn walls_vtu_string<L: ContactLaw>(world: &World<L>) -> Option<String> {
    let mut triangles: Vec<([Vector3<f64>; 3], usize)> = Vec::new();
    for (index, wall) in world.walls().iter().enumerate() {
        if let Some(mesh) = wall.shape.surface(WALL_SEGMENTS) {
            triangles.extend(mesh.triangles().map(|t| (t.map(|p| p.coords + wall.offset), index)));
        }
    }
    if triangles.is_empty() {
        return None;
    }
    let (points, cells) = (3 * triangles.len(), triangles.len());
    let mut s = String::with_capacity(300 + 100 * points);
    let _ = writeln!(s, "<?xml version=\"1.0\"?>");
    let _ = writeln!(
        s,
        "<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">"
    );
    let _ = writeln!(
        s,
        "<UnstructuredGrid><Piece NumberOfPoints=\"{points}\" NumberOfCells=\"{cells}\">"
    );
    let _ = writeln!(
        s,
        "<Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">"
    );
    for (t, _) in &triangles {
        for p in t {
            let _ = writeln!(s, "{:e} {:e} {:e}", p.x, p.y, p.z);
        }
    }
    let _ = writeln!(s, "</DataArray></Points>");
    let _ = writeln!(s, "<Cells><DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">");
    for k in 0..points {
        let _ = write!(s, "{k} ");
    }
    let _ = writeln!(s, "</DataArray><DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">");
    for k in 1..=cells {
        let _ = write!(s, "{} ", 3 * k);
    }
    // VTK cell type 5: a triangle.
    let _ = writeln!(s, "</DataArray><DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">");
    for _ in 0..cells {
        s.push_str("5 ");
    }
    let _ = writeln!(s, "</DataArray></Cells>");
    let _ = writeln!(
        s,
        "<CellData Scalars=\"wall\"><DataArray type=\"Int32\" Name=\"wall\" format=\"ascii\">"
    );
    for (_, index) in &triangles {
        let _ = write!(s, "{index} ");
    }
    let _ = writeln!(s, "</DataArray></CellData>");
    let _ = writeln!(s, "</Piece></UnstructuredGrid></VTKFile>");
    Some(s)
}

/// One time step of a `.pvd` series: its simulated time (s), the spheres' file and the walls'
/// file (if any), relative to the `.pvd`.
#[derive(Clone, Debug, PartialEq)]
pub struct SeriesStep {
    /// Simulated time (s).
    pub time: f64,
    /// The spheres' VTU file.
    pub spheres: String,
    /// The walls' VTU file, if the world has walls with a surface.
    pub walls: Option<String>,
}

/// A ParaView `.pvd` collection of `steps` (see the module docs).
pub fn pvd_string(steps: &[SeriesStep]) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n<Collection>\n",
    );
    for step in steps {
        let _ = writeln!(
            s,
            "  <DataSet timestep=\"{:e}\" part=\"0\" file=\"{}\"/>",
            step.time, step.spheres
        );
        if let Some(walls) = &step.walls {
            let _ = writeln!(
                s,
                "  <DataSet timestep=\"{:e}\" part=\"1\" file=\"{walls}\"/>",
                step.time
            );
        }
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    s
}

/// The spheres as CSV text (see the module docs); floats in Rust's shortest round-trip form.
pub fn csv_string<L: ContactLaw>(world: &World<L>) -> String {
    let mut s = String::from("x,y,z,r,vx,vy,vz,body,type\n");
    for sp in world.spheres() {
        let (p, v) = (sp.position, sp.velocity);
        let _ = writeln!(
            s,
            "{:?},{:?},{:?},{:?},{:?},{:?},{:?},{},{}",
            p.x, p.y, p.z, sp.radius, v.x, v.y, v.z, sp.body_id, sp.template
        );
    }
    s
}

/// Writes the state as CSV.
///
/// # Errors
/// [`EngineError::Io`] naming the file.
pub fn write_csv<L: ContactLaw>(world: &World<L>, path: &Path) -> Result<(), EngineError> {
    write_atomically(path, csv_string(world).as_bytes())
}

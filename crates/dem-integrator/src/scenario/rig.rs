//! The rig of a scenario: the checks of its materials and meshes, and its walls built from
//! the rig's spec (the analytic repose rig, a box, or STL meshes).

use std::sync::Arc;

use dem_geometry::GeometryError;
use dem_geometry::mesh::TriangleMesh;
use dem_geometry::primitives::{AnyWall, BoxMode, BoxWall};
use dem_geometry::rig::{Funnel, LiftedCylinder, ReposeRig, RigPart};
use nalgebra::{Point3, Vector3};

use super::load::LoadedScenario;
use super::ron_spans;
use super::schema::{MeshPartSpec, MeshRole, RigSpec, default_lift_speed};
use crate::EngineError;

impl LoadedScenario {
    /// Byte offset of the rig's field `key` (of mesh `part` of a mesh rig, when given): its
    /// value where the field is written, else the start of the mesh's entry, else the rig's
    /// value; `None` when the text cannot be followed to the rig.
    fn rig_offset(&self, part: Option<usize>, key: Option<&str>) -> Option<usize> {
        let text = self.text.as_str();
        let root = ron_spans::struct_body(text, (0, text.len()))?;
        let rig_value = ron_spans::field(text, root, "rig")?;
        let Some(rig) = ron_spans::body(text, rig_value) else { return Some(rig_value.0) };
        let (scope, fallback) = match part {
            None => (rig, rig_value.0),
            Some(k) => {
                let Some(list) =
                    ron_spans::field(text, rig, "meshes").and_then(|v| ron_spans::body(text, v))
                else {
                    return Some(rig_value.0);
                };
                let Some(&entry) = ron_spans::elements(text, list).get(k) else {
                    return Some(list.0);
                };
                let Some(fields) = ron_spans::body(text, entry) else { return Some(entry.0) };
                (fields, entry.0)
            }
        };
        Some(key.and_then(|k| ron_spans::field(text, scope, k)).map_or(fallback, |v| v.0))
    }

    /// An error at the rig's field `key` (of mesh `part`), see [`LoadedScenario::rig_offset`].
    pub(super) fn rig_error(
        &self,
        part: Option<usize>,
        key: Option<&str>,
        message: impl Into<String>,
    ) -> EngineError {
        match self.rig_offset(part, key) {
            Some(offset) => self.error_at_offset(offset, message),
            None => self.error_at("rig", message),
        }
    }

    /// Every material the rig names, with where it is written: (mesh index of a mesh rig, the
    /// field, its label in messages, the name).
    pub(super) fn rig_material_fields(&self) -> Vec<(Option<usize>, &'static str, String, &str)> {
        let rig = &self.scenario.rig;
        let mut fields =
            vec![(None, "wall_material", "rig wall_material".to_owned(), rig.wall_material())];
        match rig {
            RigSpec::Repose { funnel_material, plate_material, cylinder_material, .. } => {
                for (key, name) in [
                    ("funnel_material", funnel_material),
                    ("plate_material", plate_material),
                    ("cylinder_material", cylinder_material),
                ] {
                    if let Some(name) = name {
                        fields.push((None, key, format!("rig {key}"), name.as_str()));
                    }
                }
            }
            RigSpec::Box { .. } => {}
            RigSpec::Mesh { meshes, .. } => {
                for (k, part) in meshes.iter().enumerate() {
                    if let Some(name) = &part.material {
                        let label = format!("rig mesh {} (`{}`) material", k + 1, part.path);
                        fields.push((Some(k), "material", label, name.as_str()));
                    }
                }
            }
        }
        fields
    }

    /// The materials of the rig's walls, each once, in the order of the walls (what
    /// [`World::new`] is given as its wall materials).
    ///
    /// [`World::new`]: crate::World::new
    pub(super) fn rig_wall_materials(&self) -> Vec<&str> {
        let rig = &self.scenario.rig;
        let default = rig.wall_material();
        let mut own: Vec<Option<&String>> = Vec::new();
        match rig {
            RigSpec::Repose {
                funnel,
                lifted_cylinder,
                funnel_material,
                plate_material,
                cylinder_material,
                ..
            } => {
                // The order of ReposeRig::walls: plate, funnel (cone, tube), cylinder.
                own.push(plate_material.as_ref());
                if funnel.is_some() {
                    own.push(funnel_material.as_ref());
                }
                if lifted_cylinder.is_some() {
                    own.push(cylinder_material.as_ref());
                }
            }
            RigSpec::Box { .. } => own.push(None),
            RigSpec::Mesh { meshes, .. } => own.extend(meshes.iter().map(|p| p.material.as_ref())),
        }
        let mut names: Vec<&str> = Vec::new();
        for name in own.into_iter().map(|n| n.map_or(default, String::as_str)) {
            if !names.contains(&name) {
                names.push(name);
            }
        }
        names
    }

    /// Checks the meshes of a mesh rig without reading them: one plate, at most one funnel and
    /// one lifted cylinder, valid scales, offsets and lifting speeds.
    pub(super) fn check_mesh_rig(&self) -> Result<(), EngineError> {
        let RigSpec::Mesh { meshes, .. } = &self.scenario.rig else { return Ok(()) };
        let label = |k: usize| format!("rig mesh {} (`{}`)", k + 1, meshes[k].path);
        for (role, most) in [
            (MeshRole::Plate, "exactly one"),
            (MeshRole::Funnel, "at most one"),
            (MeshRole::LiftedCylinder, "at most one"),
        ] {
            let of_role: Vec<usize> =
                (0..meshes.len()).filter(|&k| meshes[k].role == role).collect();
            if let [first, second, ..] = of_role[..] {
                return Err(self.rig_error(
                    Some(second),
                    Some("role"),
                    format!(
                        "{}: a second mesh of role {role:?} (the first is mesh {}); a mesh rig \
                         has {most} {role:?}",
                        label(second),
                        first + 1
                    ),
                ));
            }
            if role == MeshRole::Plate && of_role.is_empty() {
                return Err(self.rig_error(
                    None,
                    Some("meshes"),
                    "rig: a mesh rig needs exactly one mesh of role Plate (the plate the pile \
                     forms on); it has none",
                ));
            }
        }
        for (k, part) in meshes.iter().enumerate() {
            if !(part.scale.is_finite() && part.scale > 0.0) {
                return Err(self.rig_error(
                    Some(k),
                    Some("scale"),
                    format!("{} scale: {} must be positive and finite", label(k), part.scale),
                ));
            }
            let (x, y, z) = part.offset;
            if !(x.is_finite() && y.is_finite() && z.is_finite()) {
                return Err(self.rig_error(
                    Some(k),
                    Some("offset"),
                    format!("{} offset: {:?} must be finite (m)", label(k), part.offset),
                ));
            }
            if let Some(speed) = part.lift_speed {
                if part.role != MeshRole::LiftedCylinder {
                    return Err(self.rig_error(
                        Some(k),
                        Some("lift_speed"),
                        format!(
                            "{} lift_speed: only a mesh of role LiftedCylinder is lifted; this \
                             one is {:?}",
                            label(k),
                            part.role
                        ),
                    ));
                }
                if !(speed.is_finite() && speed > 0.0) {
                    return Err(self.rig_error(
                        Some(k),
                        Some("lift_speed"),
                        format!(
                            "{} lift_speed: {speed} must be positive and finite (m/s)",
                            label(k)
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Reads mesh `k` of a mesh rig: scaled, then offset.
    fn read_rig_mesh(&self, k: usize, part: &MeshPartSpec) -> Result<TriangleMesh, EngineError> {
        let full = self.base_dir.join(&part.path);
        let shown = full.display().to_string();
        let fail = |what: String| {
            self.rig_error(
                Some(k),
                Some("path"),
                format!("rig mesh {} (`{}`, {:?}): {what}", k + 1, part.path, part.role),
            )
        };
        let file = std::fs::File::open(&full).map_err(|e| fail(format!("{shown}: {e}")))?;
        let mut reader = std::io::BufReader::new(file);
        let mesh =
            TriangleMesh::read_stl(&mut reader, &shown, part.scale).map_err(|e| match e {
                GeometryError::Stl { .. } => fail(e.to_string()),
                other => fail(format!("{shown}: {other}")),
            })?;
        let (x, y, z) = part.offset;
        if (x, y, z) == (0.0, 0.0, 0.0) {
            return Ok(mesh);
        }
        let shift = Vector3::new(x, y, z);
        let moved: Vec<[Point3<f64>; 3]> = mesh.triangles().map(|t| t.map(|p| p + shift)).collect();
        TriangleMesh::from_triangles(&moved).map_err(|e| fail(format!("{shown}: {e}")))
    }

    pub(super) fn rig_walls(&self) -> Result<RigBuild, EngineError> {
        match &self.scenario.rig {
            RigSpec::Repose {
                funnel,
                outlet_height,
                plate_diameter,
                lifted_cylinder,
                wall_material,
                funnel_material,
                plate_material,
                cylinder_material,
                sink_below,
            } => {
                let rig = ReposeRig {
                    funnel: funnel.map(|f| Funnel {
                        top_diameter: f.top_diameter,
                        outlet_diameter: f.outlet_diameter,
                        cone_height: f.cone_height,
                        outlet_tube_length: f.outlet_tube_length,
                    }),
                    outlet_height: *outlet_height,
                    plate_diameter: *plate_diameter,
                    lifted_cylinder: lifted_cylinder
                        .map(|c| LiftedCylinder { diameter: c.diameter, height: c.height }),
                };
                let walls =
                    rig.walls().map_err(|e| self.error_at("Repose", format!("rig: {e}")))?;
                let top = rig
                    .funnel_top_z()
                    .unwrap_or(0.0)
                    .max(lifted_cylinder.map_or(0.0, |c| c.height));
                Ok(RigBuild {
                    walls: walls
                        .into_iter()
                        .map(|w| {
                            let own = match w.part {
                                RigPart::Plate => plate_material,
                                RigPart::FunnelCone | RigPart::OutletTube => funnel_material,
                                RigPart::LiftedCylinder => cylinder_material,
                            };
                            RigWallBuild {
                                name: format!("{:?}", w.part),
                                wall: w.wall,
                                material: own.as_ref().unwrap_or(wall_material).clone(),
                                lifted: w.part == RigPart::LiftedCylinder,
                            }
                        })
                        .collect(),
                    plate: Some((rig.plate_z(), rig.plate_radius())),
                    funnel_outlet_z: funnel.map(|_| rig.plate_z() + *outlet_height),
                    sink_below: Some(*sink_below),
                    lift: lifted_cylinder.map(|c| (c.lift_speed, c.height)),
                    top,
                    half_width: rig
                        .plate_radius()
                        .max(funnel.map_or(0.0, |f| f.top_diameter / 2.0)),
                })
            }
            RigSpec::Box { min, max, wall_material } => {
                let b = BoxWall::new(
                    Point3::new(min.0, min.1, min.2),
                    Point3::new(max.0, max.1, max.2),
                    BoxMode::Container,
                )
                .map_err(|e| self.error_at("Box", format!("rig: {e}")))?;
                Ok(RigBuild {
                    walls: vec![RigWallBuild {
                        name: "box".into(),
                        wall: AnyWall::Box(b),
                        material: wall_material.clone(),
                        lifted: false,
                    }],
                    plate: Some((min.2, (max.0 - min.0).min(max.1 - min.1) / 2.0)),
                    funnel_outlet_z: None,
                    sink_below: None,
                    lift: None,
                    top: max.2,
                    half_width: (max.0 - min.0).abs().max((max.1 - min.1).abs()),
                })
            }
            RigSpec::Mesh { meshes, sink_below, wall_material } => {
                self.check_mesh_rig()?;
                let mut walls = Vec::with_capacity(meshes.len());
                let mut plate = None;
                let mut funnel_outlet_z = None;
                let mut lift = None;
                let mut top = f64::NEG_INFINITY;
                let mut half_width: f64 = 0.0;
                for (k, part) in meshes.iter().enumerate() {
                    let mesh = self.read_rig_mesh(k, part)?;
                    let mut low = Point3::from(Vector3::repeat(f64::INFINITY));
                    let mut high = Point3::from(Vector3::repeat(f64::NEG_INFINITY));
                    let mut radius: f64 = 0.0;
                    for corner in mesh.triangles().flatten() {
                        low = low.inf(&corner);
                        high = high.sup(&corner);
                        radius = radius.max(corner.x.hypot(corner.y));
                    }
                    match part.role {
                        MeshRole::Plate => plate = Some((high.z, radius)),
                        MeshRole::Funnel => funnel_outlet_z = Some(low.z),
                        MeshRole::LiftedCylinder => {
                            let speed = part.lift_speed.unwrap_or_else(default_lift_speed);
                            lift = Some((speed, high.z - low.z));
                        }
                        MeshRole::Other => {}
                    }
                    top = top.max(high.z);
                    half_width = half_width
                        .max(low.x.abs())
                        .max(high.x.abs())
                        .max(low.y.abs())
                        .max(high.y.abs());
                    walls.push(RigWallBuild {
                        name: format!("{:?} {}", part.role, part.path),
                        wall: AnyWall::Mesh(Arc::new(mesh)),
                        material: part.material.as_ref().unwrap_or(wall_material).clone(),
                        lifted: part.role == MeshRole::LiftedCylinder,
                    });
                }
                Ok(RigBuild {
                    walls,
                    plate,
                    funnel_outlet_z,
                    sink_below: Some(*sink_below),
                    lift,
                    top,
                    half_width,
                })
            }
        }
    }
}

/// One wall of a rig, before it is added to the world.
pub(super) struct RigWallBuild {
    /// Its name in the world.
    pub(super) name: String,
    /// Its shape.
    pub(super) wall: AnyWall,
    /// Its material's name.
    pub(super) material: String,
    /// Whether it is the lifted cylinder.
    pub(super) lifted: bool,
}

/// The rig as the runner needs it.
pub(super) struct RigBuild {
    pub(super) walls: Vec<RigWallBuild>,
    pub(super) plate: Option<(f64, f64)>,
    pub(super) funnel_outlet_z: Option<f64>,
    pub(super) sink_below: Option<f64>,
    pub(super) lift: Option<(f64, f64)>,
    pub(super) top: f64,
    pub(super) half_width: f64,
}

/// The walls of a scenario's rig as triangle meshes, `segments` around every round part of an
/// analytic rig (a mesh rig's meshes as read, scaled and offset): per wall, in the order the
/// world adds them, its name (the [`RigPart`] of an analytic repose rig, `box` for a box, the
/// role and path of a mesh), its material's name and its mesh (m). What `cargo xtask rig
/// --scenario` writes.
///
/// # Errors
/// As building the scenario's rig (an invalid dimension, an unreadable mesh), located in the
/// scenario file, or a wall that cannot be triangulated.
pub fn rig_meshes(
    loaded: &LoadedScenario,
    segments: usize,
) -> Result<Vec<(String, String, TriangleMesh)>, EngineError> {
    loaded
        .rig_walls()?
        .walls
        .into_iter()
        .map(|w| {
            let mesh = w.wall.to_mesh(segments).map_err(|e| {
                loaded.error_at("rig", format!("rig: wall `{}` as triangles: {e}", w.name))
            })?;
            Ok((w.name, w.material, mesh))
        })
        .collect()
}

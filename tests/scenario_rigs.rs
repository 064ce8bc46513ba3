//! The scenario layer's rigs (issue #28): per-wall materials on the analytic repose rig, rigs of
//! STL meshes, and the walls of a scenario as triangles (`rig_meshes`, what `cargo xtask rig
//! --scenario` writes).

use std::path::{Path, PathBuf};

use dem_contact::{ContactLaw, LawVisitor};
use dem_geometry::mesh::TriangleMesh;
use dem_geometry::rig::{ReposeRig, RigPart};
use dem_integrator::scenario::{
    LoadedScenario, RigInfo, RunOptions, RunResult, build, rig_meshes, run_scenario, time_step_plan,
};
use dem_integrator::{EngineError, World};
use dem_verification::data_path;

/// A fresh, empty directory for this suite.
fn temp_dir(name: &str) -> PathBuf {
    dem_verification::temp_dir("scenario-rigs", name)
}

/// A scenario of `count` spheres poured for `max_time` seconds onto `rig` (RON), with the
/// materials grain, steel and plywood; `pairs` are the pair entries (RON) and the template is
/// called "x" (so that a naive search for `"x"` finds the template, not the rig).
fn scenario(law: &str, rig: &str, pairs: &str, count: u32, max_time: f64) -> String {
    format!(
        r#"// A test scenario.
Scenario(
    name: "rig-test",
    seed: 11,
    materials: [
        (name: "grain", density: 1000.0, youngs_modulus: 5.0e6, poisson_ratio: 0.3),
        (name: "steel", density: 7800.0, youngs_modulus: 5.0e6, poisson_ratio: 0.3),
        (name: "plywood", density: 600.0, youngs_modulus: 2.0e9, poisson_ratio: 0.3),
    ],
    law: (law: "{law}", rolling: epsd),
    pairs: [
        {pairs}
    ],
    templates: [(name: "x", material: "grain", shape: Sphere(radius: 0.0025))],
    rig: {rig},
    factory: (
        region: Cylinder(x: 0.0, y: 0.0, radius: 0.035, z_min: 0.19, z_max: 0.23),
        types: [(template: "x")],
        count: {count},
        max_attempts: 500,
    ),
    time: (max_time: {max_time}, settle_speed: 0.005, settle_duration: 0.1),
)
"#
    )
}

const GRAIN_STEEL: &str = r#"(a: "grain", b: "grain", restitution: 0.3, friction: 0.5, rolling_friction: 0.2),
        (a: "grain", b: "steel", restitution: 0.5, friction: 0.5, rolling_friction: 0.01),"#;
const GRAIN_ALL: &str = r#"(a: "grain", b: "grain", restitution: 0.3, friction: 0.5, rolling_friction: 0.2),
        (a: "grain", b: "steel", restitution: 0.5, friction: 0.5, rolling_friction: 0.01),
        (a: "grain", b: "plywood", restitution: 0.1, friction: 0.7, rolling_friction: 0.2),"#;

const FUNNEL: &str =
    "(top_diameter: 0.09, outlet_diameter: 0.03, cone_height: 0.05, outlet_tube_length: 0.02)";

/// The analytic default rig, with `extra` fields (RON, each followed by a comma).
fn repose(extra: &str) -> String {
    format!(
        "Repose(funnel: {FUNNEL}, outlet_height: 0.13, plate_diameter: 0.12, \
         wall_material: \"steel\", {extra})"
    )
}

/// What a built world says about its walls and time step.
#[derive(Debug, PartialEq)]
struct Built {
    /// Per wall: its name and its material's name.
    walls: Vec<(String, String)>,
    rig: RigInfo,
    time_step: f64,
    critical_pair: String,
}

struct BuildVisitor<'a>(&'a LoadedScenario);

impl LawVisitor for BuildVisitor<'_> {
    type Output = Result<Built, EngineError>;
    fn visit<L: ContactLaw + 'static>(self, law: L) -> Self::Output {
        let (world, _, rig): (World<L>, _, _) = build(law, self.0)?;
        let names = world.material_names();
        Ok(Built {
            walls: world
                .walls()
                .iter()
                .map(|w| (w.name.clone(), names[w.material as usize].clone()))
                .collect(),
            rig,
            time_step: world.time_step(),
            critical_pair: world.critical_pair().to_owned(),
        })
    }
}

fn built(loaded: &LoadedScenario) -> Result<Built, EngineError> {
    loaded.scenario.law.dispatch(BuildVisitor(loaded)).expect("a registered law")
}

fn parse(text: &str) -> Result<LoadedScenario, EngineError> {
    LoadedScenario::parse(text, "rig-test.ron", Path::new("."))
}

fn walls(list: &[(&str, &str)]) -> Vec<(String, String)> {
    list.iter().map(|(a, b)| (a.to_string(), b.to_string())).collect()
}

/// 1-based line and column of the first `needle` after the first `after` in `text`.
fn position_of(text: &str, after: &str, needle: &str) -> (usize, usize) {
    let start = text.find(after).expect("anchor in the text");
    let offset = start + text[start..].find(needle).expect("needle after the anchor");
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().unwrap().chars().count() + 1;
    (line, column)
}

fn located(e: EngineError) -> (String, usize, usize, String) {
    match e {
        EngineError::Scenario { path, line, column, message } => (path, line, column, message),
        other => panic!("expected a located scenario error, got {other:?}"),
    }
}

#[test]
fn an_old_repose_scenario_builds_the_walls_it_always_did() {
    let path = data_path("scenarios/funnel-spheres-small.ron");
    let loaded = LoadedScenario::from_file(&path).unwrap();
    let old = built(&loaded).unwrap();
    assert_eq!(
        old.walls,
        walls(&[("Plate", "steel"), ("FunnelCone", "steel"), ("OutletTube", "steel")])
    );
    assert_eq!(old.rig.plate, Some((0.0, 0.06)));
    assert_eq!(old.rig.funnel_outlet_z, Some(0.13));
    // The new fields are not serialised when absent, so the keys of stored results (the hash of
    // the scenario's JSON) do not change.
    let json = serde_json::to_string(&loaded.scenario).unwrap();
    for field in ["funnel_material", "plate_material", "cylinder_material"] {
        assert!(!json.contains(field), "{field} in {json}");
    }
    // Naming the default material for every part is the same rig, step and walls.
    let text = std::fs::read_to_string(&path).unwrap().replace(
        "wall_material: \"steel\",",
        "wall_material: \"steel\", funnel_material: \"steel\", plate_material: \"steel\",",
    );
    let explicit = parse(&text).unwrap();
    assert!(matches!(
        explicit.scenario.rig,
        dem_integrator::scenario::RigSpec::Repose { plate_material: Some(_), .. }
    ));
    assert_eq!(built(&explicit).unwrap(), old);
}

#[test]
fn each_part_of_the_repose_rig_takes_its_own_material() {
    let base = parse(&scenario("hscm", &repose(""), GRAIN_ALL, 10, 0.1)).unwrap();
    let base = built(&base).unwrap();
    assert_eq!(
        base.walls,
        walls(&[("Plate", "steel"), ("FunnelCone", "steel"), ("OutletTube", "steel")])
    );

    let plate =
        parse(&scenario("hscm", &repose("plate_material: \"plywood\","), GRAIN_ALL, 10, 0.1))
            .unwrap();
    let plate = built(&plate).unwrap();
    assert_eq!(
        plate.walls,
        walls(&[("Plate", "plywood"), ("FunnelCone", "steel"), ("OutletTube", "steel")])
    );
    // The plate's material is in the world's wall materials: HSCM's unloading stiffness is
    // its loading stiffness over e², and the grain–plywood pair's e = 0.1 makes its step the
    // shortest.
    assert_eq!(plate.critical_pair, "grain–plywood (wall)");
    assert!(plate.time_step < base.time_step, "{} vs {}", plate.time_step, base.time_step);

    let funnel =
        parse(&scenario("hscm", &repose("funnel_material: \"plywood\","), GRAIN_ALL, 10, 0.1))
            .unwrap();
    let funnel = built(&funnel).unwrap();
    assert_eq!(
        funnel.walls,
        walls(&[("Plate", "steel"), ("FunnelCone", "plywood"), ("OutletTube", "plywood")])
    );
    // The second wall material counts too.
    assert_eq!(funnel.critical_pair, "grain–plywood (wall)");
    assert_eq!(funnel.time_step, plate.time_step);

    let lifted = "Repose(plate_diameter: 0.12, lifted_cylinder: (diameter: 0.05, height: 0.1), \
                  wall_material: \"steel\", cylinder_material: \"plywood\")";
    let lifted = parse(&scenario("hscm", lifted, GRAIN_ALL, 10, 0.1)).unwrap();
    let lifted = built(&lifted).unwrap();
    assert_eq!(lifted.walls, walls(&[("Plate", "steel"), ("LiftedCylinder", "plywood")]));
    assert_eq!(lifted.rig.lift, Some((1, 0.05, 0.1)));
}

#[test]
fn a_wall_material_in_use_needs_its_pairs() {
    // grain–plywood is missing: with the plate of plywood that is an error at `pairs` ...
    let text = scenario("hscm", &repose("plate_material: \"plywood\","), GRAIN_STEEL, 10, 0.1);
    let (_, line, column, message) = located(parse(&text).unwrap_err());
    assert_eq!((line, column), position_of(&text, "pairs", "pairs"));
    assert!(message.contains("`grain`–`plywood`"), "{message}");
    // ... but not when only a part the rig does not have is of plywood.
    let no_cylinder =
        scenario("hscm", &repose("cylinder_material: \"plywood\","), GRAIN_STEEL, 10, 0.1);
    let loaded = parse(&no_cylinder).unwrap();
    assert_eq!(
        built(&loaded).unwrap().walls,
        walls(&[("Plate", "steel"), ("FunnelCone", "steel"), ("OutletTube", "steel")])
    );
}

#[test]
fn an_unknown_part_material_is_an_error_at_its_field() {
    for field in ["plate_material", "funnel_material", "cylinder_material"] {
        let text = scenario("hscm", &repose(&format!("{field}: \"x\",")), GRAIN_ALL, 10, 0.1);
        let (path, line, column, message) = located(parse(&text).unwrap_err());
        assert_eq!(path, "rig-test.ron");
        // The value after the field, not the template that is also called "x".
        assert_eq!((line, column), position_of(&text, field, "\"x\""), "{field}: {message}");
        assert!(message.starts_with(&format!("rig {field}: unknown material `x`")), "{message}");
        assert!(message.contains("[\"grain\", \"steel\", \"plywood\"]"), "{message}");
    }
    // The default material too.
    let text = scenario("hscm", &repose("").replace("\"steel\"", "\"x\""), GRAIN_ALL, 10, 0.1);
    let (_, line, column, message) = located(parse(&text).unwrap_err());
    assert_eq!((line, column), position_of(&text, "wall_material", "\"x\""), "{message}");
    assert!(message.starts_with("rig wall_material: unknown material `x`"), "{message}");
}

/// Writes `mesh` as binary STL to `path`.
fn write_stl(mesh: &TriangleMesh, path: &Path) {
    let mut file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    mesh.write_stl_binary(&mut file).unwrap();
}

/// The default analytic rig's funnel (cone and tube merged) and plate, 64 segments, as STL
/// files `funnel.stl` and `plate.stl` in `dir`.
fn write_default_rig(dir: &Path) {
    let walls = ReposeRig::default().walls().unwrap();
    let of = |parts: &[RigPart]| {
        let meshes: Vec<TriangleMesh> = walls
            .iter()
            .filter(|w| parts.contains(&w.part))
            .map(|w| w.wall.to_mesh(64).unwrap())
            .collect();
        TriangleMesh::merged(&meshes).unwrap()
    };
    write_stl(&of(&[RigPart::FunnelCone, RigPart::OutletTube]), &dir.join("funnel.stl"));
    write_stl(&of(&[RigPart::Plate]), &dir.join("plate.stl"));
}

fn mesh_rig(parts: &[&str]) -> String {
    format!("Mesh(meshes: [{}], wall_material: \"steel\")", parts.join(", "))
}

fn run(loaded: &LoadedScenario, out: &Path) -> RunResult {
    let options = RunOptions { threads: 1, out_dir: out.to_owned(), ..RunOptions::default() };
    run_scenario(loaded, &options, &mut |_| {}).unwrap()
}

/// Spheres of a run's `final.csv`: (x, y, z).
fn final_spheres(out: &Path) -> Vec<(f64, f64, f64)> {
    std::fs::read_to_string(out.join("final.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').take(3).map(|x| x.parse().unwrap()).collect();
            (v[0], v[1], v[2])
        })
        .collect()
}

#[test]
fn a_mesh_rig_of_the_default_rig_pours_like_the_analytic_rig() {
    let dir = temp_dir("pour");
    write_default_rig(&dir);
    let rig = mesh_rig(&[
        "(path: \"funnel.stl\", role: Funnel)",
        "(path: \"plate.stl\", role: Plate, material: \"plywood\")",
    ]);
    let text = scenario("hertz-mindlin", &rig, GRAIN_ALL, 50, 0.3);
    let path = dir.join("mesh.ron");
    std::fs::write(&path, &text).unwrap();
    let mesh = LoadedScenario::from_file(&path).unwrap();
    let analytic = parse(&scenario(
        "hertz-mindlin",
        &repose("plate_material: \"plywood\","),
        GRAIN_ALL,
        50,
        0.3,
    ))
    .unwrap();

    let (m, a) = (built(&mesh).unwrap(), built(&analytic).unwrap());
    assert_eq!(m.walls, walls(&[("Funnel funnel.stl", "steel"), ("Plate plate.stl", "plywood")]));
    // The STL stores single precision: the same rig to about 1e-9 m.
    let close = |x: f64, y: f64| (x - y).abs() < 1e-8;
    let ((mz, mr), (az, ar)) = (m.rig.plate.unwrap(), a.rig.plate.unwrap());
    assert!(close(mz, az) && close(mr, ar), "plate {:?} vs {:?}", m.rig.plate, a.rig.plate);
    let (mo, ao) = (m.rig.funnel_outlet_z.unwrap(), a.rig.funnel_outlet_z.unwrap());
    assert!(close(mo, ao), "outlet {mo} vs {ao}");
    assert_eq!(m.rig.lift, None);
    // The same materials, so the same step.
    assert_eq!((m.time_step, &m.critical_pair), (a.time_step, &a.critical_pair));

    let out_mesh = dir.join("out-mesh");
    let out_analytic = dir.join("out-analytic");
    let rm = run(&mesh, &out_mesh);
    let ra = run(&analytic, &out_analytic);
    for r in [&rm, &ra] {
        assert_eq!(r.inserted, 50);
        let pile = r.pile.as_ref().unwrap();
        assert!(pile.bodies_on_plate > 0, "{pile:?}");
    }
    let (pm, pa) = (rm.pile.unwrap(), ra.pile.unwrap());
    assert!(close(pm.plate_z, pa.plate_z) && close(pm.plate_radius, pa.plate_radius));
    assert!(close(pm.funnel_outlet_z.unwrap(), pa.funnel_outlet_z.unwrap()));
    // Both funnels pass spheres, and about as many; none fell through the mesh plate.
    let below = |out: &Path| final_spheres(out).iter().filter(|s| s.2 < 0.13).count();
    let (bm, ba) = (below(&out_mesh), below(&out_analytic));
    assert!(
        bm > 0 && ba > 0 && bm.abs_diff(ba) <= 10,
        "below the outlet: mesh {bm}, analytic {ba}"
    );
    assert!(pm.bodies_on_plate.abs_diff(pa.bodies_on_plate) <= 10);
    // The discharge is counted through the mesh funnel's outlet plane, and takes about as long.
    let (dm, da) = (rm.discharge.unwrap(), ra.discharge.unwrap());
    assert!(close(dm.outlet_z, da.outlet_z), "{} vs {}", dm.outlet_z, da.outlet_z);
    assert!(
        (dm.discharge_time / da.discharge_time - 1.0).abs() < 0.25,
        "discharge times {} vs {}",
        dm.discharge_time,
        da.discharge_time
    );
    for (x, y, z) in final_spheres(&out_mesh) {
        assert!(z > 0.0 || x.hypot(y) > 0.059, "a sphere at ({x}, {y}, {z}) is under the plate");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_shipped_meshes_are_the_default_rig() {
    let dir = temp_dir("shipped");
    let funnel = data_path("rigs/aor-funnel.stl");
    let plate = data_path("rigs/aor-plate.stl");
    let rig = mesh_rig(&[
        &format!("(path: {:?}, role: Funnel)", funnel.display().to_string()),
        &format!("(path: {:?}, role: Plate)", plate.display().to_string()),
    ]);
    let path = dir.join("shipped.ron");
    std::fs::write(&path, scenario("hertz-mindlin", &rig, GRAIN_STEEL, 10, 0.1)).unwrap();
    let loaded = LoadedScenario::from_file(&path).unwrap();
    let b = built(&loaded).unwrap();
    let close = |x: f64, y: f64| (x - y).abs() < 1e-8;
    let (z, r) = b.rig.plate.unwrap();
    assert!(close(z, 0.0) && close(r, 0.06), "plate {z} {r}");
    assert!(close(b.rig.funnel_outlet_z.unwrap(), 0.13));
    let parts = rig_meshes(&loaded, 64).unwrap();
    let counts: Vec<usize> = parts.iter().map(|p| p.2.len()).collect();
    assert_eq!(counts, [1792, 704]);
    let top = parts[0].2.triangles().flatten().map(|p| p.z).fold(f64::MIN, f64::max);
    assert!(close(top, 0.2), "funnel top {top}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn rig_meshes_gives_every_analytic_wall() {
    let loaded =
        parse(&scenario("hscm", &repose("plate_material: \"plywood\","), GRAIN_ALL, 10, 0.1))
            .unwrap();
    let parts = rig_meshes(&loaded, 64).unwrap();
    let names: Vec<(&str, &str, usize)> =
        parts.iter().map(|(n, m, mesh)| (n.as_str(), m.as_str(), mesh.len())).collect();
    assert_eq!(
        names,
        [("Plate", "plywood", 64), ("FunnelCone", "steel", 128), ("OutletTube", "steel", 128)]
    );
}

#[test]
fn a_mesh_rig_written_by_rig_meshes_reads_back_as_the_same_rig() {
    // Analytic rig → rig_meshes → STL files → mesh rig: the same plate and outlet.
    let dir = temp_dir("roundtrip");
    let analytic = parse(&scenario("hscm", &repose(""), GRAIN_STEEL, 10, 0.1)).unwrap();
    let mut entries = Vec::new();
    for (k, (name, _, mesh)) in rig_meshes(&analytic, 48).unwrap().iter().enumerate() {
        let file = format!("part{k}.stl");
        write_stl(mesh, &dir.join(&file));
        let role = match name.as_str() {
            "Plate" => "Plate",
            "FunnelCone" => "Funnel",
            _ => "Other",
        };
        entries.push(format!("(path: {file:?}, role: {role})"));
    }
    let refs: Vec<&str> = entries.iter().map(String::as_str).collect();
    let path = dir.join("roundtrip.ron");
    std::fs::write(&path, scenario("hscm", &mesh_rig(&refs), GRAIN_STEEL, 10, 0.1)).unwrap();
    let mesh = built(&LoadedScenario::from_file(&path).unwrap()).unwrap();
    let a = built(&analytic).unwrap();
    let (mz, mr) = mesh.rig.plate.unwrap();
    let (az, ar) = a.rig.plate.unwrap();
    assert!((mz - az).abs() < 1e-8 && (mr - ar).abs() < 1e-8);
    // The cone's lowest point is its outlet rim, where the analytic tube starts (z = 0.15): the
    // funnel role was given to the cone alone here.
    assert!((mesh.rig.funnel_outlet_z.unwrap() - 0.15).abs() < 1e-8);
    assert_eq!(mesh.walls.len(), 3);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn mesh_paths_are_resolved_by_standalone() {
    let dir = temp_dir("standalone");
    write_default_rig(&dir);
    let rig = mesh_rig(&[
        "(path: \"funnel.stl\", role: Funnel)",
        "(path: \"plate.stl\", role: Plate, scale: 1.0)",
    ]);
    let path = dir.join("s.ron");
    std::fs::write(&path, scenario("hscm", &rig, GRAIN_STEEL, 10, 0.1)).unwrap();
    let loaded = LoadedScenario::from_file(&path).unwrap();
    let standalone = loaded.standalone();
    let dem_integrator::scenario::RigSpec::Mesh { meshes, .. } = &standalone.rig else {
        panic!("a mesh rig")
    };
    assert_eq!(Path::new(&meshes[0].path), dir.join("funnel.stl"));
    assert_eq!(Path::new(&meshes[1].path), dir.join("plate.stl"));
    // The standalone scenario builds from anywhere.
    let elsewhere = LoadedScenario {
        scenario: standalone,
        text: String::new(),
        path: "elsewhere.ron".into(),
        base_dir: PathBuf::from("/nonexistent"),
    };
    let (there, here) = (built(&elsewhere).unwrap(), built(&loaded).unwrap());
    assert_eq!((there.rig, there.time_step), (here.rig, here.time_step));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn mesh_options_scale_offset_and_lift() {
    let dir = temp_dir("options");
    write_default_rig(&dir);
    // A cylinder of 50 × 100 mm in millimetres, standing on the plate.
    let cylinder = dem_geometry::Cylinder::new(
        nalgebra::Point3::origin(),
        nalgebra::Vector3::z(),
        25.0,
        100.0,
    )
    .unwrap()
    .to_mesh(32)
    .unwrap();
    write_stl(&cylinder, &dir.join("cylinder-mm.stl"));
    let rig = mesh_rig(&[
        "(path: \"plate.stl\", role: Plate, offset: (0.0, 0.0, 0.01))",
        "(path: \"cylinder-mm.stl\", role: LiftedCylinder, scale: 0.001, offset: (0.0, 0.0, 0.01), \
         lift_speed: 0.02, material: \"plywood\")",
    ]);
    let path = dir.join("o.ron");
    std::fs::write(&path, scenario("hscm", &rig, GRAIN_ALL, 10, 0.1)).unwrap();
    let b = built(&LoadedScenario::from_file(&path).unwrap()).unwrap();
    let (z, r) = b.rig.plate.unwrap();
    assert!((z - 0.01).abs() < 1e-8 && (r - 0.06).abs() < 1e-8, "{z} {r}");
    assert_eq!(b.rig.funnel_outlet_z, None);
    let (wall, speed, height) = b.rig.lift.unwrap();
    assert_eq!((wall, speed), (1, 0.02));
    assert!((height - 0.1).abs() < 1e-8, "{height}");
    assert_eq!(b.walls[1].1, "plywood");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_mesh_rig_needs_one_plate_and_at_most_one_funnel() {
    let none =
        scenario("hscm", &mesh_rig(&["(path: \"f.stl\", role: Funnel)"]), GRAIN_STEEL, 1, 0.1);
    let (_, line, column, message) = located(parse(&none).unwrap_err());
    assert_eq!((line, column), position_of(&none, "meshes", "["), "{message}");
    assert!(message.contains("exactly one mesh of role Plate"), "{message}");

    let two = scenario(
        "hscm",
        &mesh_rig(&[
            "(path: \"p.stl\", role: Plate)",
            "(path: \"f.stl\", role: Funnel)",
            "(path: \"g.stl\", role: Funnel)",
        ]),
        GRAIN_STEEL,
        1,
        0.1,
    );
    let (_, line, column, message) = located(parse(&two).unwrap_err());
    assert_eq!((line, column), position_of(&two, "g.stl", "Funnel"), "{message}");
    assert!(message.contains("second mesh of role Funnel"), "{message}");

    let two_plates = scenario(
        "hscm",
        &mesh_rig(&["(path: \"p.stl\", role: Plate)", "(path: \"q.stl\", role: Plate)"]),
        GRAIN_STEEL,
        1,
        0.1,
    );
    let (_, line, column, _) = located(parse(&two_plates).unwrap_err());
    assert_eq!((line, column), position_of(&two_plates, "q.stl", "Plate"));

    let lifted_plate = scenario(
        "hscm",
        &mesh_rig(&["(path: \"p.stl\", role: Plate, lift_speed: 0.1)"]),
        GRAIN_STEEL,
        1,
        0.1,
    );
    let (_, line, column, message) = located(parse(&lifted_plate).unwrap_err());
    assert_eq!((line, column), position_of(&lifted_plate, "lift_speed", "0.1"), "{message}");

    let bad_scale = scenario(
        "hscm",
        &mesh_rig(&["(path: \"p.stl\", role: Plate, scale: -1.0)"]),
        GRAIN_STEEL,
        1,
        0.1,
    );
    let (_, line, column, message) = located(parse(&bad_scale).unwrap_err());
    assert_eq!((line, column), position_of(&bad_scale, "scale", "-1.0"), "{message}");
}

#[test]
fn an_unknown_mesh_material_is_an_error_at_its_mesh() {
    let text = scenario(
        "hscm",
        &mesh_rig(&[
            "(path: \"p.stl\", role: Plate, material: \"steel\")",
            "(path: \"o.stl\", role: Other, material: \"x\")",
        ]),
        GRAIN_STEEL,
        1,
        0.1,
    );
    let (_, line, column, message) = located(parse(&text).unwrap_err());
    assert_eq!((line, column), position_of(&text, "o.stl", "\"x\""), "{message}");
    assert!(
        message.starts_with("rig mesh 2 (`o.stl`) material: unknown material `x`"),
        "{message}"
    );
    // A mesh's own material needs its pairs.
    let text = scenario(
        "hscm",
        &mesh_rig(&["(path: \"p.stl\", role: Plate, material: \"plywood\")"]),
        GRAIN_STEEL,
        1,
        0.1,
    );
    let (_, _, _, message) = located(parse(&text).unwrap_err());
    assert!(message.contains("`grain`–`plywood`"), "{message}");
}

/// The error of building a mesh rig whose plate is the file `plate.stl` holding `bytes` (or
/// no such file), with the position of the plate's `path` value in the scenario.
fn plate_error(name: &str, bytes: Option<&[u8]>) -> (String, usize, usize, String) {
    let dir = temp_dir(name);
    write_default_rig(&dir);
    if let Some(bytes) = bytes {
        std::fs::write(dir.join("bad.stl"), bytes).unwrap();
    }
    let rig =
        mesh_rig(&["(path: \"funnel.stl\", role: Funnel)", "(path: \"bad.stl\", role: Plate)"]);
    let text = scenario("hscm", &rig, GRAIN_STEEL, 1, 0.1);
    let path = dir.join("broken.ron");
    std::fs::write(&path, &text).unwrap();
    let loaded = LoadedScenario::from_file(&path).unwrap();
    let error = located(time_step_plan(&loaded).unwrap_err());
    assert_eq!(error.0, path.display().to_string());
    assert_eq!((error.1, error.2), position_of(&text, "meshes", "\"bad.stl\""), "{}", error.3);
    let stl = dir.join("bad.stl").display().to_string();
    assert!(error.3.contains(&stl), "{} does not name {stl}", error.3);
    assert!(error.3.starts_with("rig mesh 2 (`bad.stl`, Plate): "), "{}", error.3);
    let _ = std::fs::remove_dir_all(&dir);
    error
}

#[test]
fn a_missing_stl_is_an_error_at_its_path() {
    let (_, _, _, message) = plate_error("missing", None);
    assert!(message.contains("No such file"), "{message}");
}

#[test]
fn a_corrupt_stl_is_an_error_at_its_path() {
    // A binary STL cut in the middle of a triangle.
    let mut bytes = Vec::new();
    ReposeRig::default().walls().unwrap()[0]
        .wall
        .to_mesh(16)
        .unwrap()
        .write_stl_binary(&mut bytes)
        .unwrap();
    let cut = &bytes[..84 + 50 * 3 + 20];
    let (_, _, _, message) = plate_error("truncated", Some(cut));
    assert!(message.contains("truncated") && message.contains("triangle 4 of 16"), "{message}");
    // Garbage: no "solid" line, so read as binary with a count far beyond the bytes there are.
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let garbage: Vec<u8> = (0..1000)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 32) as u8
        })
        .collect();
    let (_, _, _, message) = plate_error("garbage", Some(&garbage));
    assert!(message.contains("bad.stl: "), "{message}");
    // Shorter than a binary header.
    let (_, _, _, message) = plate_error("short", Some(b"12345"));
    assert!(message.contains("not a readable STL"), "{message}");
    // An empty file, an ASCII STL with no facet and a broken ASCII STL.
    let (_, _, _, message) = plate_error("empty", Some(b""));
    assert!(message.contains("not a readable STL"), "{message}");
    let (_, _, _, message) = plate_error("no-facets", Some(b"solid plate\nendsolid plate\n"));
    assert!(message.contains("holds no triangles"), "{message}");
    let (_, _, _, message) = plate_error(
        "bad-ascii",
        Some(b"solid plate\n  facet normal 0 0 1\n    outer loop\n oops\n"),
    );
    assert!(message.contains("triangle 1"), "{message}");
    // A binary STL whose only triangle has no area.
    let mut flat = vec![0u8; 80];
    flat.extend_from_slice(&1u32.to_le_bytes());
    flat.extend_from_slice(&[0u8; 50]);
    let (_, _, _, message) = plate_error("degenerate", Some(&flat));
    assert!(message.contains("no valid triangle"), "{message}");
}

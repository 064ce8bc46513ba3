//! The LIGGGHTS deck's insertion and stop rules in a scenario (issue #28): the factory's
//! per-event `batch`, the `settle_empty` region and the `SphereKinetic` settle measure, with the
//! located errors of their bad values.

use std::path::{Path, PathBuf};

use dem_contact::{ContactLaw, LawVisitor};
use dem_integrator::observe::{rms_speed, sphere_kinetic_speed};
use dem_integrator::scenario::{LoadedScenario, RunOptions, build, run_scenario};
use dem_integrator::{EngineError, World};
use nalgebra::{UnitQuaternion, Vector3};

/// A fresh, empty directory for this suite.
fn temp_dir(name: &str) -> PathBuf {
    dem_verification::temp_dir("stop-rules", name)
}

/// Spheres of radius 2.5 mm poured into a closed 0.1 m box; `factory` and `time` are the
/// fields (RON) inside those two structs.
fn scenario(factory: &str, time: &str) -> String {
    format!(
        r#"Scenario(
    name: "stop-rules",
    seed: 5,
    materials: [
        (name: "grain", density: 1000.0, youngs_modulus: 5.0e6, poisson_ratio: 0.3),
        (name: "steel", density: 7800.0, youngs_modulus: 5.0e6, poisson_ratio: 0.3),
    ],
    law: (law: "hertz-mindlin", rolling: epsd2),
    pairs: [
        (a: "grain", b: "grain", restitution: 0.3, friction: 0.5, rolling_friction: 0.2),
        (a: "grain", b: "steel", restitution: 0.5, friction: 0.5, rolling_friction: 0.2),
    ],
    templates: [(name: "ball", material: "grain", shape: Sphere(radius: 0.0025))],
    rig: Box(min: (-0.05, -0.05, 0.0), max: (0.05, 0.05, 0.1), wall_material: "steel"),
    factory: (
        region: Box(min: (-0.04, -0.04, 0.05), max: (0.04, 0.04, 0.09)),
        types: [(template: "ball")],
        {factory}
    ),
    time: ({time}),
)
"#
    )
}

fn parse(text: &str) -> Result<LoadedScenario, EngineError> {
    LoadedScenario::parse(text, "stop-rules.ron", Path::new("."))
}

/// The factory's total after each of its first `events` events (fewer if it is done first).
struct Totals {
    loaded: LoadedScenario,
    events: usize,
}

impl LawVisitor for Totals {
    type Output = Result<Vec<u64>, EngineError>;
    fn visit<L: ContactLaw + 'static>(self, law: L) -> Self::Output {
        let (mut world, mut factory, _): (World<L>, _, _) = build(law, &self.loaded)?;
        let mut totals = Vec::new();
        while totals.len() < self.events && !factory.done() {
            factory.insert_due(&mut world)?;
            if factory.state().events as usize > totals.len() {
                totals.push(factory.inserted());
            }
            world.step()?;
        }
        Ok(totals)
    }
}

fn totals(text: &str, events: usize) -> Vec<u64> {
    let loaded = parse(text).unwrap();
    let law = loaded.scenario.law.clone();
    law.dispatch(Totals { loaded, events }).expect("a registered law").unwrap()
}

#[test]
fn a_batch_inserts_that_many_per_event_and_what_is_left_at_the_last() {
    // 25 spheres in batches of 10 every 0.01 s from t = 0: 10, 20, 25 (LIGGGHTS
    // insert/rate/region with particlerate x insert_every x dt = 10). The box holds them with
    // room to spare, so no body waits.
    let text = scenario(
        "count: 25, batch: Some(10), start: 0.0, interval: 0.01,",
        "time_step: Some(2e-5), max_time: 0.1",
    );
    assert_eq!(totals(&text, 4), vec![10, 20, 25]);
    // The same count at a rate of 1030 /s follows ⌊rate t⌋ + 1 instead: 1, 11, 21, 25. (A
    // rate whose ⌊rate t⌋ falls on an integer at an event would read the world's clock, a sum
    // of steps, a hair early: 1000 /s gives 1, 10, 20.)
    let text = scenario(
        "count: 25, rate: Some(1030.0), start: 0.0, interval: 0.01,",
        "time_step: Some(2e-5), max_time: 0.1",
    );
    assert_eq!(totals(&text, 4), vec![1, 11, 21, 25]);
}

/// The error of building `text`, as displayed.
fn build_error(text: &str) -> String {
    struct Build(LoadedScenario);
    impl LawVisitor for Build {
        type Output = Result<(), EngineError>;
        fn visit<L: ContactLaw + 'static>(self, law: L) -> Self::Output {
            let _: (World<L>, _, _) = build(law, &self.0)?;
            Ok(())
        }
    }
    let loaded = match parse(text) {
        Ok(l) => l,
        Err(e) => return e.to_string(),
    };
    let law = loaded.scenario.law.clone();
    match law.dispatch(Build(loaded)).expect("a registered law") {
        Ok(()) => panic!("built a scenario that should be refused"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_batch_with_a_rate_or_of_zero_and_an_empty_region_without_volume_are_refused_where_written() {
    let text = scenario(
        "count: 25,\n        rate: Some(1000.0),\n        batch: Some(10),",
        "max_time: 0.1",
    );
    let e = build_error(&text);
    assert!(e.starts_with("stop-rules.ron:20:9:") && e.contains("not both"), "{e}");
    let text = scenario("count: 25,\n        batch: Some(0),", "max_time: 0.1");
    let e = build_error(&text);
    assert!(e.starts_with("stop-rules.ron:19:9:") && e.contains("inserts nothing"), "{e}");
    let text = scenario(
        "count: 25,",
        "max_time: 0.1,\n        settle_empty: Some(Disc(centre: (0.0, 0.0, 0.05), radius: 0.01))",
    );
    let e = build_error(&text);
    assert!(e.starts_with("stop-rules.ron:21:9:") && e.contains("no volume"), "{e}");
    let text = scenario(
        "count: 25,",
        "max_time: 0.1,\n        settle_empty: Some(Cylinder(x: 0.0, y: 0.0, radius: -0.01, \
         z_min: 0.0, z_max: 0.1))",
    );
    let e = build_error(&text);
    assert!(e.starts_with("stop-rules.ron:21:9:") && e.contains("settle_empty"), "{e}");
    let text = scenario("count: 25,", "max_time: 0.1, settle_measure: Atoms");
    let e = build_error(&text);
    assert!(e.starts_with("stop-rules.ron:20:") && e.contains("Atoms"), "{e}");
}

/// Runs `text` and returns (settled, simulated time).
fn run(text: &str, name: &str) -> (bool, f64) {
    let loaded = parse(text).unwrap();
    let options = RunOptions { threads: 1, out_dir: temp_dir(name), ..RunOptions::default() };
    let result = run_scenario(&loaded, &options, &mut |_| {}).unwrap();
    let _ = std::fs::remove_dir_all(&options.out_dir);
    (result.settled, result.time)
}

#[test]
fn a_settle_region_holding_a_sphere_keeps_the_run_going_and_an_empty_one_does_not() {
    // Five spheres dropped 5-9 cm onto the floor of the box settle within 0.6 s. A settle
    // region over the floor (z < 1 cm) always holds them, so that run goes on to max_time; one
    // above them (z 2-4 cm) is empty once they have landed, and the run stops as without it.
    let factory = "count: 5,";
    let plain = run(&scenario(factory, "max_time: 1.5, check_interval: 0.01"), "plain");
    assert!(plain.0 && plain.1 < 1.0, "{plain:?}");
    let floor = run(
        &scenario(
            factory,
            "max_time: 1.5, check_interval: 0.01,\n        settle_empty: \
             Some(Box(min: (-0.05, -0.05, 0.0), max: (0.05, 0.05, 0.01)))",
        ),
        "floor",
    );
    assert!(!floor.0 && floor.1 >= 1.5 - 1e-9, "{floor:?}");
    let above = run(
        &scenario(
            factory,
            "max_time: 1.5, check_interval: 0.01,\n        settle_empty: \
             Some(Cylinder(x: 0.0, y: 0.0, radius: 0.05, z_min: 0.02, z_max: 0.04))",
        ),
        "above",
    );
    assert_eq!(above, plain);
}

/// A spinning straw at rest: the two settle measures of [`SettleMeasure`].
struct Spin;

impl LawVisitor for Spin {
    type Output = Result<(f64, f64), EngineError>;
    fn visit<L: ContactLaw + 'static>(self, law: L) -> Self::Output {
        let text = scenario("count: 1,", "max_time: 0.1").replace(
            "Sphere(radius: 0.0025)",
            "Spheres([(-0.004, 0.0, 0.0, 0.001), (0.0, 0.0, 0.0, 0.002), (0.004, 0.0, 0.0, 0.001)])",
        );
        let loaded = parse(&text)?;
        let (mut world, _, _): (World<L>, _, _) = build(law, &loaded)?;
        // About z at 10 rad/s: the centre sphere is still, the end spheres (a volume of 1/8 of
        // the centre's each; the centre of mass is the middle) move at 0.04 m/s.
        world.add_body(
            0,
            1.0,
            Vector3::new(0.0, 0.0, 0.05),
            UnitQuaternion::identity(),
            Vector3::zeros(),
            Vector3::new(0.0, 0.0, 10.0),
        )?;
        Ok((rms_speed(&world), sphere_kinetic_speed(&world)))
    }
}

#[test]
fn the_sphere_kinetic_speed_sees_rotation_weighted_by_sphere_volume() {
    let law = parse(&scenario("count: 1,", "max_time: 0.1")).unwrap().scenario.law;
    let (bodies, spheres) = law.dispatch(Spin).expect("a registered law").unwrap();
    assert_eq!(bodies, 0.0);
    // √((2 · 1 · 0.04²) / (1 + 8 + 1)): the end spheres weigh r³ = 1, the centre 8 (in mm³).
    let expected = (2.0_f64 * 0.04 * 0.04 / 10.0).sqrt();
    assert!((spheres - expected).abs() < 1e-12 * expected, "{spheres} against {expected}");
}

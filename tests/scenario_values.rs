//! Every scenario value the engine cannot work with is refused where it is written (issue #31):
//! each error names the file, the line and column of the field, and the field, in a sentence
//! (no Rust debug text). Also the factory that cannot place its bodies and the corrupt
//! checkpoint.

use std::path::Path;

use dem_contact::{ContactLaw, LawVisitor};
use dem_integrator::scenario::{LoadedScenario, RunOptions, build, run_scenario};
use dem_integrator::{EngineError, World};
use dem_verification::mutation::{Mutation, mutate, mutation};
use proptest::prelude::*;

/// A small scenario with every value this suite varies on a line of its own.
const BASE: &str = r#"Scenario(
    name: "values",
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
        count: 25,
        start: 0.0,
    ),
    time: (
        max_time: 0.1,
        settle_speed: 0.005,
        settle_duration: 0.1,
        check_interval: 0.005,
        safety_factor: 0.2,
    ),
    outputs: (
        profile_bins: 20,
        azimuths: 8,
    ),
)
"#;

const PATH: &str = "values.ron";

fn parse(text: &str) -> Result<LoadedScenario, EngineError> {
    LoadedScenario::parse(text, PATH, Path::new("."))
}

/// Parses and builds `text` (without running it).
fn load_and_build(text: &str) -> Result<(), EngineError> {
    struct Build(LoadedScenario);
    impl LawVisitor for Build {
        type Output = Result<(), EngineError>;
        fn visit<L: ContactLaw + 'static>(self, law: L) -> Self::Output {
            let _: (World<L>, _, _) = build(law, &self.0)?;
            Ok(())
        }
    }
    let loaded = parse(text)?;
    let law = loaded.scenario.law.clone();
    law.dispatch(Build(loaded)).expect("a registered law")
}

/// The base scenario with `old` replaced by `new` (which must occur once).
fn mutated(old: &str, new: &str) -> String {
    assert_eq!(BASE.matches(old).count(), 1, "`{old}` must occur once in the base scenario");
    BASE.replacen(old, new, 1)
}

/// 1-based line and column of the first `field:` at or after where `new` was put in.
fn field_position(text: &str, new: &str, field: &str) -> (usize, usize) {
    let start = text.find(new).expect("the replacement in the text");
    let offset = start + text[start..].find(&format!("{field}:")).expect("the field");
    let before = &text[..offset];
    (before.matches('\n').count() + 1, before.rsplit('\n').next().unwrap().chars().count() + 1)
}

/// Requires the scenario with `old` replaced by `new` to be refused at `field` (its line and
/// column) with a message naming `field` and none of Rust's debug text.
fn refused_at(old: &str, new: &str, field: &str) -> String {
    let text = mutated(old, new);
    let e = match load_and_build(&text) {
        Ok(()) => panic!("`{new}` was accepted"),
        Err(e) => e,
    };
    let shown = e.to_string();
    let (line, column) = field_position(&text, new, field);
    assert!(
        shown.starts_with(&format!("{PATH}:{line}:{column}: ")),
        "`{new}` should be refused at {PATH}:{line}:{column}: {shown}"
    );
    assert!(shown.contains(field), "`{new}`: the message should name `{field}`: {shown}");
    for debug in ["{ ", "Some(", "Error {", "kind:", "Vector3", "Matrix"] {
        assert!(!shown.contains(debug), "`{new}`: debug text `{debug}` in: {shown}");
    }
    shown
}

#[test]
fn the_base_scenario_is_accepted() {
    load_and_build(BASE).unwrap();
}

#[test]
fn output_intervals_that_are_not_positive_and_finite_are_refused_at_their_field() {
    for value in ["0.0", "-0.1", "NaN", "inf"] {
        let new = format!("profile_bins: 20,\n        vtu_interval: {value},");
        refused_at("profile_bins: 20,", &new, "vtu_interval");
        let new = format!("profile_bins: 20,\n        checkpoint_interval: {value},");
        refused_at("profile_bins: 20,", &new, "checkpoint_interval");
    }
    refused_at("profile_bins: 20,", "profile_bins: 0,", "profile_bins");
    refused_at("azimuths: 8,", "azimuths: 0,", "azimuths");
}

#[test]
fn time_values_out_of_range_are_refused_at_their_field() {
    for value in ["0.0", "-1.0", "NaN"] {
        refused_at("max_time: 0.1,", &format!("max_time: {value},"), "max_time");
    }
    refused_at("settle_speed: 0.005,", "settle_speed: -0.005,", "settle_speed");
    refused_at("settle_speed: 0.005,", "settle_speed: 0.0,", "settle_speed");
    refused_at("check_interval: 0.005,", "check_interval: -0.005,", "check_interval");
    refused_at("check_interval: 0.005,", "check_interval: 0.0,", "check_interval");
    refused_at("settle_duration: 0.1,", "settle_duration: -0.1,", "settle_duration");
    for value in ["5.0", "0.0", "-0.2", "NaN"] {
        refused_at("safety_factor: 0.2,", &format!("safety_factor: {value},"), "safety_factor");
    }
    let after = "max_time: 0.1,";
    refused_at(after, "max_time: 0.1,\n        time_step: -1e-5,", "time_step");
    refused_at(after, "max_time: 0.1,\n        time_step: Some(0.0),", "time_step");
    refused_at(after, "max_time: 0.1,\n        skin: -0.001,", "skin");
    // A step above the stable one is refused at the step too, with the numbers.
    let e = refused_at(after, "max_time: 0.1,\n        time_step: 1e-2,", "time_step");
    assert!(e.contains("exceeds the stable step"), "{e}");
}

#[test]
fn factory_values_that_insert_nothing_are_refused_at_their_field() {
    refused_at("count: 25,", "count: 0,", "count");
    // Starting at or after max_time inserts nothing before the run ends.
    refused_at("start: 0.0,", "start: 0.1,", "start");
    refused_at("start: 0.0,", "start: -1.0,", "start");
    refused_at("start: 0.0,", "start: 0.0,\n        interval: 0.0,", "interval");
    refused_at("start: 0.0,", "start: 0.0,\n        rate: -3.0,", "rate");
    // A region smaller than the body (radius 2.5 mm) can hold none.
    let e = refused_at(
        "region: Box(min: (-0.04, -0.04, 0.05), max: (0.04, 0.04, 0.09)),",
        "region: Box(min: (0.0, 0.0, 0.05), max: (0.004, 0.004, 0.054)),",
        "region",
    );
    assert!(e.contains("cannot hold a body of template `ball`"), "{e}");
}

#[test]
fn region_errors_are_sentences_at_the_region() {
    let region = "region: Box(min: (-0.04, -0.04, 0.05), max: (0.04, 0.04, 0.09)),";
    let e = refused_at(
        region,
        "region: Box(min: (0.04, -0.04, 0.05), max: (-0.04, 0.04, 0.09)),",
        "region",
    );
    assert!(e.contains("on x min is 0.04 and max -0.04"), "{e}");
    let e = refused_at(
        region,
        "region: Cylinder(x: 0.0, y: 0.0, radius: -0.03, z_min: 0.05, z_max: 0.09),",
        "region",
    );
    assert!(e.contains("radius must be positive and finite; it is -0.03 m"), "{e}");
    let e = refused_at(
        "safety_factor: 0.2,",
        "safety_factor: 0.2,\n        settle_empty: Box(min: (0.0, 0.0, 0.1), max: (0.1, 0.1, 0.0)),",
        "settle_empty",
    );
    assert!(e.contains("on z min is 0.1 and max 0"), "{e}");
}

#[test]
fn a_bad_material_value_is_blamed_on_the_material_not_the_pairs() {
    let steel = "(name: \"steel\", density: 7800.0, youngs_modulus: 5.0e6, poisson_ratio: 0.3)";
    let with = |field: &str, value: &str| {
        let old = match field {
            "density" => "density: 7800.0",
            "youngs_modulus" => "youngs_modulus: 5.0e6, poisson_ratio: 0.3),\n    ],",
            _ => "poisson_ratio: 0.3),\n    ],",
        };
        let new = match field {
            "youngs_modulus" => format!("youngs_modulus: {value}, poisson_ratio: 0.3),\n    ],"),
            "poisson_ratio" => format!("poisson_ratio: {value}),\n    ],"),
            _ => format!("{field}: {value}"),
        };
        (old.to_owned(), new)
    };
    assert!(BASE.contains(steel));
    for (field, value) in [
        ("density", "-7800.0"),
        ("density", "0.0"),
        ("youngs_modulus", "-5.0e6"),
        ("youngs_modulus", "NaN"),
        ("poisson_ratio", "0.5"),
        ("poisson_ratio", "-1.0"),
        ("poisson_ratio", "0.7"),
    ] {
        let (old, new) = with(field, value);
        let e = refused_at(&old, &new, field);
        assert!(e.starts_with(&format!("{PATH}:6:")) && e.contains("`steel`"), "{e}");
    }
    // A pair coefficient out of range is the pair's, on its line.
    let e = load_and_build(&mutated(
        "(a: \"grain\", b: \"steel\", restitution: 0.5,",
        "(a: \"grain\", b: \"steel\", restitution: 2.5,",
    ))
    .unwrap_err()
    .to_string();
    assert!(e.starts_with(&format!("{PATH}:11:9: ")) && e.contains("restitution"), "{e}");
}

#[test]
fn a_factory_whose_region_is_full_stops_with_an_error_naming_region_and_count() {
    // 2000 spheres of radius 2.5 mm at once into a 2 cm cube, which holds a few dozen: without a
    // rate, the factory gives up after MAX_FAILED_BODIES bodies in a row found no room.
    struct Insert(LoadedScenario);
    impl LawVisitor for Insert {
        type Output = Result<u64, EngineError>;
        fn visit<L: ContactLaw + 'static>(self, law: L) -> Self::Output {
            let (mut world, mut factory, _): (World<L>, _, _) = build(law, &self.0)?;
            factory.insert_due(&mut world)
        }
    }
    let text = mutated("count: 25,", "count: 2000,").replacen(
        "region: Box(min: (-0.04, -0.04, 0.05), max: (0.04, 0.04, 0.09)),",
        "region: Box(min: (0.0, 0.0, 0.05), max: (0.02, 0.02, 0.07)),",
        1,
    );
    let loaded = parse(&text).unwrap();
    let law = loaded.scenario.law.clone();
    let started = std::time::Instant::now();
    let e = law.dispatch(Insert(loaded)).unwrap().unwrap_err().to_string();
    assert!(
        e.contains("Box min (0, 0, 0.05) max (0.02, 0.02, 0.07)")
            && e.contains("of count 2000 inserted")
            && e.contains("found no room"),
        "{e}"
    );
    assert!(started.elapsed().as_secs() < 60, "took {:?}", started.elapsed());
}

#[test]
fn a_truncated_checkpoint_is_refused_in_a_sentence() {
    let out = dem_verification::temp_dir("scenario-values", "checkpoint");
    let loaded = parse(&mutated("count: 25,", "count: 5,")).unwrap();
    let stop =
        RunOptions { threads: 1, out_dir: out.clone(), stop_at: Some(0.002), ..Default::default() };
    let e = run_scenario(&loaded, &stop, &mut |_| {}).unwrap_err().to_string();
    assert!(e.contains("stopped at"), "{e}");
    let path = out.join("checkpoint.cbor");
    let bytes = std::fs::read(&path).unwrap();
    let half = bytes.len() / 2;
    std::fs::write(&path, &bytes[..half]).unwrap();
    let resume =
        RunOptions { threads: 1, out_dir: out.clone(), resume: true, ..Default::default() };
    let e = run_scenario(&loaded, &resume, &mut |_| {}).unwrap_err().to_string();
    assert!(
        e.contains("checkpoint.cbor: is not a readable checkpoint")
            && e.contains(&format!("truncated at byte {half}?")),
        "{e}"
    );
    assert!(!e.contains("Io(") && !e.contains("kind:") && !e.contains("UnexpectedEof"), "{e}");
    let _ = std::fs::remove_dir_all(&out);
}

// Mutated scenarios: loading and building (without running) give Ok or an error, never a panic.

/// Parses and builds a mutated shipped scenario; proptest reports a panic as a failure.
fn load_mutated(name: &str, edits: &[Mutation]) {
    let path = dem_verification::data_path(&format!("scenarios/{name}"));
    let text = std::fs::read_to_string(&path).unwrap();
    let text = mutate(&text, edits);
    let base = path.parent().unwrap();
    struct Build(LoadedScenario);
    impl LawVisitor for Build {
        type Output = Result<(), EngineError>;
        fn visit<L: ContactLaw + 'static>(self, law: L) -> Self::Output {
            let _: (World<L>, _, _) = build(law, &self.0)?;
            Ok(())
        }
    }
    let Ok(loaded) = LoadedScenario::parse(&text, name, base) else { return };
    let law = loaded.scenario.law.clone();
    if let Ok(Err(e)) = law.dispatch(Build(loaded)) {
        assert!(!e.to_string().is_empty());
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_shipped_scenarios_are_refused_or_built_never_a_panic(
        edits in proptest::collection::vec(mutation(), 1..4),
    ) {
        for name in [
            "funnel-spheres-small.ron",
            "lifted-cylinder-spheres.ron",
            "ball-count-3.ron",
            "calibration-quick.ron",
        ] {
            load_mutated(name, &edits);
        }
    }
}

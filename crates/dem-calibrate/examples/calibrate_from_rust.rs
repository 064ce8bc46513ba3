//! A whole calibration from Rust: a configuration built in code, the shipped quick scenario
//! made smaller, the piles run by local workers into a temporary result store, and the typed
//! optimum printed.
//!
//! ```sh
//! cargo run --release -p dem-calibrate --example calibrate_from_rust
//! ```
//!
//! Two factors (stalk–stalk static and rolling friction) on a face-centred design with two
//! centre points are 10 piles, and one verification pile; the quick scenario's 200 bodies become
//! 100, so the whole run takes well under two minutes on two cores. The pile is far too small
//! for a meaningful angle: this shows the API, `cargo xtask calibrate` is the study.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use dem_calibrate::config::{
    Alpha, CalibrationConfig, DesignConfig, Factor, MeasurementConfig, Parameter, Profile,
    TargetConfig,
};
use dem_calibrate::simulate::write_scenario;
use dem_calibrate::{CalibrateOptions, LocalWorkers, Store, calibrate};
use dem_integrator::scenario::LoadedScenario;

/// The shipped quick-profile scenario this example shrinks.
const QUICK_SCENARIO: &str =
    concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/calibration/quick.scenario.ron");

/// Bodies poured (the quick scenario pours 200).
const BODIES: u64 = 100;

fn main() -> ExitCode {
    let dir = std::env::temp_dir().join(format!("dem-calibrate-example-{}", std::process::id()));
    let outcome = run(&dir);
    // The store is scratch: a second run starts from nothing, like CI.
    std::fs::remove_dir_all(&dir).ok();
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", dem_calibrate::error::chain(&e));
            ExitCode::FAILURE
        }
    }
}

fn run(dir: &Path) -> dem_calibrate::Result<()> {
    // The base scenario: the quick one with fewer bodies, written where the configuration says
    // its profile's scenario is (relative to the configuration file).
    let mut base = LoadedScenario::from_file(Path::new(QUICK_SCENARIO))
        .map_err(|e| dem_calibrate::Error::Engine(e.to_string()))?
        .standalone();
    base.factory.count = BODIES;
    let config_file = dir.join("calibration.ron");
    write_scenario(&dir.join("tiny.scenario.ron"), &base, "// The quick scenario, 100 bodies.\n")?;

    let config = tiny_config();
    config.check()?;
    let store = Store::open(&dir.join("runs"))?;
    let options = CalibrateOptions::new(&config_file, "tiny");
    let calibration = calibrate(&config, &LocalWorkers::all_cores(), &store, &options)?;

    let o = &calibration.optimum;
    println!("design: {} piles, fit R² = {:.3}", calibration.design.len(), calibration.fit.r2);
    for (name, value) in &o.actual {
        println!("optimum {name} = {value:.3} (coded {:+.3})", o.coded[name]);
    }
    println!(
        "predicted {:.2}° (target {:.2}°, {}reachable in the box), desirability {:.3}",
        o.predicted_deg,
        config.target.angle_deg,
        if o.target_reachable { "" } else { "not " },
        o.desirability
    );
    if let Some(v) = &calibration.verification {
        println!("verification: {:.2}° over {} pile(s)", v.mean_deg, v.angles_deg.len());
    }
    Ok(())
}

/// Two factors of the stalk–stalk pair, the quick profile's measurement made cheaper, one
/// profile named `tiny`.
fn tiny_config() -> CalibrationConfig {
    let stalk =
        |parameter: fn(String, String) -> Parameter| parameter("stalk".into(), "stalk".into());
    let profiles = BTreeMap::from([(
        "tiny".to_owned(),
        Profile {
            description: "the quick scenario with 100 bodies: an API demonstration".into(),
            scenario: PathBuf::from("tiny.scenario.ron"),
            repeats: 1,
            verification_repeats: 1,
        },
    )]);
    CalibrationConfig {
        name: "example".into(),
        factors: vec![
            Factor {
                name: "b".into(),
                description: "stalk–stalk static friction".into(),
                parameter: stalk(Parameter::Friction),
                low: 0.3,
                high: 0.7,
            },
            Factor {
                name: "c".into(),
                description: "stalk–stalk rolling friction".into(),
                parameter: stalk(Parameter::RollingFriction),
                low: 0.1,
                high: 0.3,
            },
        ],
        design: DesignConfig {
            alpha: Alpha::FaceCentred,
            centre_points: Some(2),
            seed: 2024,
            model: "quadratic".into(),
        },
        target: TargetConfig { angle_deg: 15.0, sd_deg: 2.0, lower_deg: 5.0, upper_deg: 25.0 },
        bounds: None,
        measurement: MeasurementConfig { azimuths: 2, image_width_px: 400, band: (0.2, 0.8) },
        profiles,
        compare_with: None,
    }
}

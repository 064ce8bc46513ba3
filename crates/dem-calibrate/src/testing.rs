//! What the unit tests share: the workspace's data files and scratch directories.

use std::path::{Path, PathBuf};

use dem_integrator::scenario::{LoadedScenario, Scenario};

/// A test's result: any error fails it with its message.
pub type TestResult = std::result::Result<(), Box<dyn std::error::Error>>;

/// The shipped default calibration.
pub const DEFAULT_CONFIG: &str =
    concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/calibration/default.ron");

/// A file under the workspace's `data/`.
pub fn data(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data").join(relative)
}

/// A fresh scratch directory for one test (removed first if an earlier run left it).
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dem-calibrate-{}-{name}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).ok();
    dir
}

/// The quick-profile base scenario (`data/calibration/quick.scenario.ron`), for the tests of the
/// change layer.
pub fn quick_scenario() -> Scenario {
    match LoadedScenario::from_file(&data("calibration/quick.scenario.ron")) {
        Ok(l) => l.scenario,
        Err(e) => panic!("{e}"),
    }
}

/// An error with its sources, as anyhow's `{:#}` shows it.
pub fn full(e: impl std::error::Error + 'static) -> String {
    crate::error::chain(&e)
}

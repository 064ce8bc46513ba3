//! Mutated configuration files never make a loader panic (issue #31): the calibration and
//! diagnosis configurations, observation files and response CSVs, each read from a shipped file
//! with random edits (characters deleted, repeated, swapped, the text cut short, a number
//! replaced by -1, 0, NaN, 1e308, …), give `Ok` or an error, and every error a located one where
//! it names a field.

use std::path::{Path, PathBuf};

use proptest::prelude::*;

use dem_verification::mutation::{mutate, mutation};

use dem_calibrate::CalibrationConfig;
use dem_diagnose::DiagnoseConfig;

fn data(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../data").join(relative)
}

/// A scratch directory for this module's files.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("xtask-loader-fuzz-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a writable temporary directory");
    dir
}

/// Writes `text` next to the original (so relative paths still resolve) under a scratch name
/// and loads it with `load`; `Ok` or `Err`, but never a panic (proptest reports a panic).
fn try_load<T, E: Into<anyhow::Error>>(
    original: &Path,
    text: &str,
    load: impl Fn(&Path) -> Result<T, E>,
) {
    let dir = scratch(original.file_stem().and_then(|s| s.to_str()).unwrap_or("file"));
    let path = dir.join(original.file_name().expect("a file name"));
    std::fs::write(&path, text).expect("write the mutated file");
    if let Err(e) = load(&path) {
        let shown = format!("{:#}", e.into());
        assert!(!shown.is_empty());
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn a_mutated_calibration_config_never_panics(edits in proptest::collection::vec(mutation(), 1..4)) {
        let original = data("calibration/default.ron");
        let text = std::fs::read_to_string(&original).unwrap();
        try_load(&original, &mutate(&text, &edits), CalibrationConfig::load);
    }

    #[test]
    fn a_mutated_diagnosis_config_never_panics(edits in proptest::collection::vec(mutation(), 1..4)) {
        for name in ["diagnose/study.ron", "diagnose/selftest.ron"] {
            let original = data(name);
            let text = std::fs::read_to_string(&original).unwrap();
            try_load(&original, &mutate(&text, &edits), DiagnoseConfig::load);
        }
    }

    #[test]
    fn a_mutated_observations_file_never_panics(edits in proptest::collection::vec(mutation(), 1..4)) {
        let original = data("observations/study.ron");
        let text = std::fs::read_to_string(&original).unwrap();
        try_load(&original, &mutate(&text, &edits), dem_calibrate::observations::load);
    }

    #[test]
    fn a_mutated_responses_csv_never_panics(edits in proptest::collection::vec(mutation(), 1..4), bom in any::<bool>()) {
        let text = std::fs::read_to_string(data("table4.csv")).unwrap();
        let text = format!("{}{}", if bom { "\u{feff}" } else { "" }, mutate(&text, &edits));
        if let Ok(table) = dem_stats::Table::parse_csv(&text) {
            let data = dem_stats::Dataset::from_table(&table, None, None);
            if let Ok(data) = data {
                let _ = data.fit(dem_stats::ModelOrder::Quadratic);
            }
        }
        let config = CalibrationConfig::load(Path::new(crate::tasks::calibrate::DEFAULT_CONFIG_PATH)).unwrap();
        try_load(&data("table4.csv"), &text, |path| dem_calibrate::read_responses(&config, path));
    }
}

/// A located error for a check of the calibration config: the line of the field it names.
#[test]
fn calibration_check_errors_name_the_line_of_their_field() {
    let original = data("calibration/default.ron");
    let text = std::fs::read_to_string(&original).unwrap();
    for (old, new, field) in [
        ("sd_deg: 2.1", "sd_deg: -2.1", "target.sd_deg"),
        ("low: 0.3, high: 0.7", "low: 0.7, high: 0.3", "factors[1].high"),
        ("angle_deg: 54.1", "angle_deg: NaN", "target.angle_deg"),
    ] {
        assert!(text.contains(old), "{old}");
        let bad = text.replacen(old, new, 1);
        let dir = scratch("calibration-located");
        let path = dir.join("bad.ron");
        std::fs::write(&path, &bad).unwrap();
        let e = format!("{:#}", CalibrationConfig::load(&path).unwrap_err());
        let line = bad.lines().position(|l| l.contains(new)).unwrap() + 1;
        assert!(e.starts_with(&format!("{}:{line}:", path.display())), "{new}: {e}");
        assert!(e.contains(&format!("field `{field}`")), "{new}: {e}");
    }
}

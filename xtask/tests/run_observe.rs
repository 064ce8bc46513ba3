//! A run's output directory is a finished measurement: `cargo xtask run` keeps the scenario it
//! ran (standing alone, relative paths resolved), so `cargo xtask observe` reads the directory
//! as it stands, wherever the scenario came from.

use std::path::Path;
use std::process::Command;

const CLUMP: &str = "x,y,z,r\n-2.0e-3,0,0,2.0e-3\n2.0e-3,0,0,2.0e-3\n";

mod common;

fn xtask(args: &[&str], paths: &[&Path]) -> std::process::Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_xtask"));
    c.args(args);
    c.args(paths);
    c.output().expect("start xtask")
}

fn ok(output: &std::process::Output, what: &str) {
    assert!(
        output.status.success(),
        "{what} failed: {}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
}

#[test]
fn a_run_directory_keeps_its_scenario_and_observe_reads_it_as_it_stands() {
    let dir = std::env::temp_dir().join(format!("xtask-run-observe-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let source = dir.join("source");
    std::fs::create_dir_all(&source).expect("temp dir");
    std::fs::write(source.join("doublet.csv"), CLUMP).expect("clump");
    let scenario = common::tiny_pour("run-observe-test", 5, "pair", r#"Csv(path: "doublet.csv")"#);
    std::fs::write(source.join("pile.ron"), scenario).expect("scenario");
    let out = dir.join("out");

    let run = xtask(&["run", "--threads", "1", "--out"], &[&out, &source.join("pile.ron")]);
    ok(&run, "xtask run");
    let kept_path = out.join("scenario.ron");
    let kept = std::fs::read_to_string(&kept_path).expect("the run keeps scenario.ron");
    let absolute = source.join("doublet.csv").display().to_string();
    assert!(kept.contains(&absolute), "the clump path is made absolute:\n{kept}");

    // The kept scenario stands alone: copied elsewhere it still finds its clump file, and run
    // into its own directory it is left as it was.
    let elsewhere = dir.join("elsewhere");
    std::fs::create_dir_all(&elsewhere).expect("another dir");
    std::fs::copy(&kept_path, elsewhere.join("moved.ron")).expect("copy");
    ok(&xtask(&["run", "--check"], &[&elsewhere.join("moved.ron")]), "the moved scenario");
    let again = xtask(&["run", "--threads", "1", "--out"], &[&out, &kept_path]);
    ok(&again, "xtask run of the kept scenario");
    assert_eq!(std::fs::read_to_string(&kept_path).expect("still there"), kept);

    // `observe` needs no --scenario for it.
    let observations = dir.join("tests.ron");
    let observe = xtask(&["observe", "--out"], &[&observations, &out]);
    ok(&observe, "xtask observe");
    let text = std::fs::read_to_string(&observations).expect("observations written");
    assert!(text.contains("height"), "a pile height is observed:\n{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Off a terminal (here, with standard error piped) `run` logs plain progress lines, prints a
/// one-screen summary instead of the whole result, and writes `result.json`; `--check` sizes the
/// run and estimates its wall time (issue #31).
#[test]
fn a_run_off_a_terminal_logs_progress_lines_and_prints_a_summary() {
    let dir = std::env::temp_dir().join(format!("xtask-run-summary-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    let scenario = common::tiny_pour("run-summary-test", 2, "ball", "Sphere(radius: 0.004)");
    let file = dir.join("pile.ron");
    std::fs::write(&file, scenario).expect("scenario");
    let out = dir.join("out");

    let mut c = Command::new(env!("CARGO_BIN_EXE_xtask"));
    c.env("PEANUT_LOG_INTERVAL", "0").args(["run", "--threads", "1", "--out"]).arg(&out).arg(&file);
    let run = c.output().expect("start xtask");
    ok(&run, "xtask run");
    let log = String::from_utf8_lossy(&run.stderr);
    let lines: Vec<&str> = log.lines().filter(|l| l.contains(" run: ")).collect();
    assert!(lines.len() >= 3, "expected progress lines, got:\n{log}");
    assert!(lines.iter().all(|l| l.contains("ETA") && l.contains("elapsed")), "{log}");
    assert!(lines.last().is_some_and(|l| l.contains("ETA done")), "{log}");
    let summary = String::from_utf8_lossy(&run.stdout);
    assert!(summary.lines().count() <= 15, "not one screen:\n{summary}");
    assert!(summary.contains("run-summary-test") && summary.contains("pile:"), "{summary}");
    assert!(summary.contains("angle: geometric"), "{summary}");
    assert!(!summary.contains("profile_heights"), "the whole result on stdout:\n{summary}");
    let result: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("result.json")).expect("result.json"))
            .expect("json");
    assert!(summary.contains(&format!("after {} steps", result["steps"])), "{summary}");

    let check = xtask(&["run", "--check", "--threads", "2"], &[&file]);
    ok(&check, "xtask run --check");
    let plan: serde_json::Value = serde_json::from_slice(&check.stdout).expect("json");
    let dt = plan["time_step"].as_f64().expect("time step");
    let max_steps = plan["cost"]["max_steps"].as_u64().expect("max steps");
    assert_eq!(max_steps, (0.6 / dt).ceil() as u64);
    assert_eq!(plan["cost"]["spheres"].as_f64(), Some(40.0));
    let minutes = &plan["estimate"]["minutes_at_most"];
    let (low, high) = (minutes[0].as_f64().expect("low"), minutes[1].as_f64().expect("high"));
    // 40 spheres × max_steps at 80–450 ns over 1.7 effective threads.
    let expected = 40.0 * max_steps as f64 * 80e-9 / 60.0 / 1.7;
    assert!((low - expected).abs() < 1e-9 * expected.max(1.0), "{low} against {expected}");
    assert!((high / low - 450.0 / 80.0).abs() < 1e-9, "{high} / {low}");
    let _ = std::fs::remove_dir_all(&dir);
}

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

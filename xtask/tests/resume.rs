//! A calibration killed part-way and restarted with the same command recomputes nothing that
//! finished (issue #7). The design is a two-factor CCD over a tiny scenario (a few dozen spheres),
//! run with `--simulate-only` so the test exercises the store, not the statistics.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant, SystemTime};

mod common;

fn config(dir: &Path) -> String {
    format!(
        r#"(
    name: "resume-test",
    factors: [
        (name: "b", description: "friction", parameter: Friction("grain", "grain"), low: 0.3, high: 0.7),
        (name: "c", description: "rolling friction", parameter: RollingFriction("grain", "grain"), low: 0.1, high: 0.3),
    ],
    design: (alpha: Rotatable, centre_points: Some(5), seed: 7, model: "quadratic"),
    target: (angle_deg: 30.0, sd_deg: 1.0, lower_deg: 20.0, upper_deg: 40.0),
    measurement: (azimuths: 1, image_width_px: 400, band: (0.2, 0.8)),
    profiles: {{ "default": (description: "tiny", scenario: "{}", repeats: 1, verification_repeats: 1) }},
)"#,
        dir.join("tiny.scenario.ron").display()
    )
}

fn results(store: &Path) -> Vec<(PathBuf, SystemTime)> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir(store).into_iter().flatten().flatten() {
        let path = entry.path().join("result.json");
        if let Ok(meta) = std::fs::metadata(&path) {
            found.push((path, meta.modified().unwrap_or(SystemTime::UNIX_EPOCH)));
        }
    }
    found.sort();
    found
}

#[test]
fn a_killed_calibration_resumes_without_recomputing() {
    let dir = std::env::temp_dir().join(format!("xtask-resume-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    let scenario = common::tiny_pour("resume-test", 1, "ball", "Sphere(radius: 0.004)");
    std::fs::write(dir.join("tiny.scenario.ron"), scenario).expect("scenario");
    std::fs::write(dir.join("config.ron"), config(&dir)).expect("config");
    let out = dir.join("out");
    let command = || {
        let mut c = Command::new(env!("CARGO_BIN_EXE_xtask"));
        c.args(["calibrate", "--simulate-only", "--workers", "1", "--config"])
            .arg(dir.join("config.ron"))
            .arg("--out")
            .arg(&out)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        c
    };
    // Start, wait for a few finished piles, and kill it.
    let mut child = command().spawn().expect("start xtask");
    let started = Instant::now();
    while results(&out.join("runs")).len() < 3 {
        if let Ok(Some(status)) = child.try_wait() {
            panic!("calibration ended ({status}) before it could be killed");
        }
        assert!(started.elapsed() < Duration::from_secs(300), "no results after 300 s");
        std::thread::sleep(Duration::from_millis(50));
    }
    child.kill().expect("kill");
    let _ = child.wait();
    let before = results(&out.join("runs"));
    assert!(
        before.len() >= 3 && before.len() < 13,
        "{} of 13 finished before the kill",
        before.len()
    );

    // Restart with the same command: it reports the finished piles and leaves them untouched.
    let rerun = command().output().expect("rerun");
    let log = String::from_utf8_lossy(&rerun.stderr);
    assert!(rerun.status.success(), "rerun failed:\n{log}");
    assert!(log.contains(&format!("{} already in the store", before.len())), "{log}");
    let after = results(&out.join("runs"));
    assert_eq!(after.len(), 13, "every design point finished on the rerun");
    for (path, modified) in &before {
        let again = after.iter().find(|(p, _)| p == path).map(|(_, m)| *m);
        assert_eq!(again, Some(*modified), "{} was recomputed", path.display());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

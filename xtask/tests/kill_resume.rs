//! A run killed with SIGKILL at a random moment resumes from its last checkpoint to the same
//! final state, bit for bit, as a run that was never interrupted (issue #31). The checkpoints
//! come every 0.02 s of simulated time and the checks every 0.013 s, so the run is killed between
//! the two clocks; that a checkpoint keeps its own clock is held by the engine suite's
//! `checkpoints_keep_their_own_clock`.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

mod common;

/// A pour of 150 spheres, about three seconds of wall time on one thread.
fn scenario() -> String {
    common::tiny_pour("kill-resume", 3, "ball", "Sphere(radius: 0.003)")
        .replace("count: 40", "count: 150")
        .replace(
            "time: (max_time: 0.6, settle_speed: 0.02, settle_duration: 0.05),",
            "time: (max_time: 1.2, settle_speed: 0.02, settle_duration: 0.05, check_interval: 0.013),\n    \
             outputs: (checkpoint_interval: 0.02),",
        )
}

fn xtask_run(scenario: &Path, out: &Path, resume: bool) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_xtask"));
    c.args(["run", "--threads", "1"]).arg(scenario).arg("--out").arg(out);
    if resume {
        c.arg("--resume");
    }
    c.stdout(Stdio::null()).stderr(Stdio::piped());
    c
}

fn succeeded(output: &Output, what: &str) {
    assert!(
        output.status.success(),
        "{what} failed ({}):\n{}",
        output.status,
        String::from_utf8_lossy(&output.stderr)
    );
}

#[test]
fn a_run_killed_at_a_random_moment_resumes_bit_for_bit() {
    let dir = std::env::temp_dir().join(format!("xtask-kill-resume-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join("pour.ron");
    let text = scenario();
    assert!(text.contains("count: 150") && text.contains("checkpoint_interval"), "{text}");
    std::fs::write(&file, text).expect("scenario");

    // The uninterrupted run, and how long it takes.
    let straight = dir.join("straight");
    let started = Instant::now();
    succeeded(&xtask_run(&file, &straight, false).output().expect("run"), "the straight run");
    let wall = started.elapsed();

    // Killed at a random moment after its first checkpoint, up to three times if it finishes first.
    let killed = dir.join("killed");
    let nanos = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.subsec_nanos());
    let mut fraction = 0.15 + 0.6 * f64::from(nanos % 1000) / 1000.0;
    let mut was_killed = false;
    for _ in 0..3 {
        let _ = std::fs::remove_dir_all(&killed);
        let mut child = xtask_run(&file, &killed, false).spawn().expect("start xtask run");
        let started = Instant::now();
        while !killed.join("checkpoint.cbor").is_file() {
            if let Ok(Some(status)) = child.try_wait() {
                panic!("the run ended ({status}) before its first checkpoint");
            }
            assert!(started.elapsed() < Duration::from_secs(120), "no checkpoint after 120 s");
            std::thread::sleep(Duration::from_millis(5));
        }
        let delay = wall.mul_f64(fraction);
        eprintln!("killing {delay:?} after the first checkpoint (the straight run took {wall:?})");
        std::thread::sleep(delay);
        if child.try_wait().ok().flatten().is_none() {
            child.kill().expect("SIGKILL");
            let _ = child.wait();
            was_killed = !killed.join("result.json").is_file();
        }
        if was_killed {
            break;
        }
        fraction /= 2.0;
    }
    assert!(was_killed, "the run finished before it could be killed, three times");

    let resumed = xtask_run(&file, &killed, true).output().expect("resume");
    succeeded(&resumed, "the resumed run");
    for name in ["final.csv", "final.vtu"] {
        let a = std::fs::read(straight.join(name)).expect("straight output");
        let b = std::fs::read(killed.join(name)).expect("resumed output");
        assert!(a == b, "{name} differs between the straight and the killed-and-resumed run");
    }
    let steps = |dir: &Path| -> u64 {
        let text = std::fs::read_to_string(dir.join("result.json")).expect("result.json");
        let json: serde_json::Value = serde_json::from_str(&text).expect("json");
        json["steps"].as_u64().expect("steps")
    };
    assert_eq!(steps(&straight), steps(&killed));
    let _ = std::fs::remove_dir_all(&dir);
}

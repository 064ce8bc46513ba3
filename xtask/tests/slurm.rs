//! The Slurm executor against a real Slurm (issue #9).
//!
//! `calibration_through_slurm_matches_local` and `diagnosis_through_slurm_matches_local` are
//! `#[ignore]`d: they need a running Slurm, which `.ci/run` starts (`.ci/slurm/start.sh`) before
//! running them with `--ignored`, `SLURM_CONF` set.
//! Run by hand without `SLURM_CONF`, it starts one itself with the same script (root and apt
//! needed) and stops it at the end. Where Slurm cannot start or does not answer, it fails with the
//! tail of the daemons' logs; it never passes without having run.
//!
//! The dry-run test needs no Slurm and runs everywhere.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

const XTASK: &str = env!("CARGO_BIN_EXE_xtask");
const REPO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/..");

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("xtask-slurm-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// `--dry-run` writes the script and prints it with the sbatch command; nothing is submitted
/// (there may be no Slurm at all here).
#[test]
fn dry_run_prints_the_job_script_and_the_sbatch_command() {
    let dir = temp_dir("dry");
    let template = dir.join("site.sh");
    let default = std::fs::read_to_string(format!("{REPO}/xtask/src/executor/job-template.sh"))
        .expect("default template");
    std::fs::write(&template, default.replace("# module load rust", "module load rust/1.90"))
        .expect("template");
    let output = Command::new(XTASK)
        .args(["calibrate", "--quick", "--executor", "slurm", "--dry-run"])
        .args(["--partition", "short", "--account", "agri", "--time", "00:30:00"])
        .args(["--cpus-per-task", "2", "--workdir"])
        .arg(dir.join("work"))
        .arg("--out")
        .arg(dir.join("out"))
        .arg("--job-template")
        .arg(&template)
        .output()
        .expect("run xtask");
    let stdout = text(&output.stdout);
    assert!(output.status.success(), "{}\n{stdout}", text(&output.stderr));
    for line in [
        "#SBATCH --partition=short",
        "#SBATCH --account=agri",
        "#SBATCH --time=00:30:00",
        "#SBATCH --cpus-per-task=2",
        "module load rust/1.90",
        "--threads 2",
    ] {
        assert!(stdout.contains(line), "no {line:?} in\n{stdout}");
    }
    let sbatch = stdout.lines().find(|l| l.starts_with("sbatch ")).expect("an sbatch line");
    assert!(sbatch.contains("--array=0-19"), "{sbatch}");
    let script = sbatch.rsplit(' ').next().map(PathBuf::from).expect("a script path");
    assert!(script.is_file(), "{} not written", script.display());
    // Every scenario the script names exists: the script could be submitted as printed.
    let scenarios = stdout.lines().filter(|l| l.contains("scenario.ron'")).count();
    assert_eq!(scenarios, 20, "{stdout}");
    assert!(!dir.join("work/submissions.json").exists(), "a dry run recorded a submission");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A Slurm started by this test (when `SLURM_CONF` was not set), stopped on drop.
struct OwnSlurm {
    state: PathBuf,
}

impl Drop for OwnSlurm {
    fn drop(&mut self) {
        let _ =
            Command::new("bash").arg(format!("{REPO}/.ci/slurm/stop.sh")).arg(&self.state).status();
    }
}

/// The tail of the daemons' logs beside `slurm.conf`.
fn daemon_logs(conf: &Path) -> String {
    let dir = conf.parent().unwrap_or(Path::new("."));
    let mut out = String::new();
    for name in ["munged.log", "slurmctld.log", "slurmd.log"] {
        let path = dir.join(name);
        let body = std::fs::read_to_string(&path).unwrap_or_else(|e| format!("({e})"));
        let lines: Vec<&str> = body.lines().collect();
        let tail = lines[lines.len().saturating_sub(30)..].join("\n");
        out.push_str(&format!("----- {}\n{tail}\n", path.display()));
    }
    out
}

/// A Slurm that answers: the one `SLURM_CONF` names, or one started here.
fn slurm() -> (PathBuf, Option<OwnSlurm>) {
    let (conf, own) = match std::env::var_os("SLURM_CONF") {
        Some(conf) => (PathBuf::from(conf), None),
        None => {
            let state =
                std::env::temp_dir().join(format!("xtask-slurm-daemons-{}", std::process::id()));
            let started = Command::new("bash")
                .arg(format!("{REPO}/.ci/slurm/start.sh"))
                .arg(&state)
                .output()
                .expect("run .ci/slurm/start.sh");
            let own = OwnSlurm { state: state.clone() };
            assert!(
                started.status.success(),
                "Slurm did not start:\n{}\n{}",
                text(&started.stdout),
                text(&started.stderr)
            );
            let _ = CONF.set(state.join("slurm.conf"));
            (state.join("slurm.conf"), Some(own))
        }
    };
    let sinfo = slurm_command("sinfo").args(["--noheader", "--format=%T"]).output();
    match sinfo {
        Ok(o) if o.status.success() && text(&o.stdout).contains("idle") => {}
        Ok(o) => panic!(
            "Slurm ({}) does not answer with an idle node: {}{}\n{}",
            conf.display(),
            text(&o.stdout),
            text(&o.stderr),
            daemon_logs(&conf)
        ),
        Err(e) => panic!("sinfo: {e} (is slurm-wlm installed?)\n{}", daemon_logs(&conf)),
    }
    (conf, own)
}

/// The `slurm.conf` of a Slurm this test started: handed to every child process through its own
/// environment, so that the test never changes its own.
static CONF: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();

fn slurm_command(program: &str) -> Command {
    let mut c = Command::new(program);
    if let Some(conf) = CONF.get() {
        c.env("SLURM_CONF", conf);
    }
    c
}

fn xtask(args: &[&str], log: &Path) -> Command {
    let mut c = slurm_command(XTASK);
    let file = std::fs::File::create(log).expect("log file");
    c.args(args).stdout(Stdio::null()).stderr(Stdio::from(file));
    c
}

fn read_json(path: &Path) -> Option<Value> {
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}

fn wait_for<T>(
    what: &str,
    limit: Duration,
    child: &mut Child,
    log: &Path,
    mut f: impl FnMut() -> Option<T>,
) -> T {
    let start = Instant::now();
    loop {
        if let Some(v) = f() {
            return v;
        }
        if let Ok(Some(status)) = child.try_wait() {
            panic!(
                "xtask ended ({status}) while waiting for {what}:\n{}",
                std::fs::read_to_string(log).unwrap_or_default()
            );
        }
        assert!(
            start.elapsed() < limit,
            "no {what} after {limit:?}:\n{}",
            std::fs::read_to_string(log).unwrap_or_default()
        );
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// Array id and index of a running task of `array`, from squeue.
fn running_task(array: u64) -> Option<usize> {
    let out = slurm_command("squeue")
        .args(["--me", "--noheader", "--array", "--format=%F|%K|%T"])
        .output()
        .ok()?;
    text(&out.stdout).lines().find_map(|l| {
        let cells: Vec<&str> = l.trim().split('|').collect();
        (cells.len() == 3 && cells[0] == array.to_string() && cells[2] == "RUNNING")
            .then(|| cells[1].parse().ok())
            .flatten()
    })
}

fn queued(array: u64) -> usize {
    let out =
        slurm_command("squeue").args(["--me", "--noheader", "--array", "--format=%F"]).output();
    out.map(|o| text(&o.stdout).lines().filter(|l| l.trim() == array.to_string()).count())
        .unwrap_or(0)
}

/// Submissions in a record: (array id, keys by index).
fn submissions(work: &Path) -> Vec<(Option<u64>, Vec<String>)> {
    let Some(record) = read_json(&work.join("submissions.json")) else { return Vec::new() };
    record["submissions"]
        .as_array()
        .map(|subs| {
            subs.iter()
                .map(|s| {
                    let keys = s["tasks"]
                        .as_array()
                        .map(|t| {
                            t.iter().map(|t| t["key"].as_str().unwrap_or("").to_owned()).collect()
                        })
                        .unwrap_or_default();
                    (s["job_id"].as_u64(), keys)
                })
                .collect()
        })
        .unwrap_or_default()
}

/// summary.json without run times, which differ between any two runs.
fn comparable(mut v: Value) -> Value {
    fn strip(v: &mut Value) {
        match v {
            Value::Object(map) => {
                map.remove("wall_s");
                map.values_mut().for_each(strip);
            }
            Value::Array(items) => items.iter_mut().for_each(strip),
            _ => {}
        }
    }
    strip(&mut v);
    v
}

/// The local reference: `PEANUT_SLURM_REFERENCE` (the summary.json of CI's own
/// `cargo xtask calibrate --quick`, same configuration and seed), or a local run made here.
fn local_reference(dir: &Path) -> (Value, Option<PathBuf>) {
    if let Some(path) = std::env::var_os("PEANUT_SLURM_REFERENCE").map(PathBuf::from) {
        let summary = read_json(&path)
            .unwrap_or_else(|| panic!("PEANUT_SLURM_REFERENCE {}: no summary", path.display()));
        let runs = path.parent().map(|p| p.join("runs"));
        return (summary, runs);
    }
    let out = dir.join("local");
    let log = dir.join("local.log");
    let status = xtask(&["calibrate", "--quick", "--out", out.to_str().expect("utf-8 path")], &log)
        .status()
        .expect("local run");
    assert!(
        status.success(),
        "local reference run failed:\n{}",
        std::fs::read_to_string(&log).unwrap_or_default()
    );
    (read_json(&out.join("summary.json")).expect("local summary"), Some(out.join("runs")))
}

fn finished_keys(runs: &Path) -> Vec<String> {
    let mut keys: Vec<String> = std::fs::read_dir(runs)
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.path().join("result.json").is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    keys.sort();
    keys
}

fn fake_binary(dir: &Path, name: &str, body: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, format!("#!/bin/sh\n{body}\n")).expect("fake binary");
    let _ = Command::new("chmod").arg("+x").arg(&path).status();
    path
}

/// `calibrate --quick` through Slurm with a stand-in for the xtask binary.
fn stand_in_args<'a>(out: &'a Path, workdir: Option<&'a Path>, bin: &'a Path) -> Vec<&'a str> {
    let path = |p: &'a Path| p.to_str().expect("utf-8 path");
    let mut args = vec!["calibrate", "--quick", "--executor", "slurm", "--poll-interval", "1"];
    args.extend(["--out", path(out), "--xtask-bin", path(bin)]);
    if let Some(w) = workdir {
        args.extend(["--workdir", path(w)]);
    }
    args
}

#[test]
#[ignore = "needs a running Slurm: .ci/run starts one and runs this with --ignored"]
fn calibration_through_slurm_matches_local() {
    let (_conf, _own) = slurm();
    let dir = temp_dir("calibrate");
    let out = dir.join("out");
    let work = dir.join("work");
    let args: Vec<String> = [
        "calibrate",
        "--quick",
        "--executor",
        "slurm",
        "--time",
        "00:20:00",
        "--cpus-per-task",
        "1",
        "--poll-interval",
        "1",
        "--out",
        out.to_str().expect("utf-8"),
        "--workdir",
        work.to_str().expect("utf-8"),
    ]
    .map(str::to_owned)
    .to_vec();
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let clock = Instant::now();
    let stage =
        |what: &str| eprintln!("slurm test: {what} at {:.0} s", clock.elapsed().as_secs_f64());

    // 1. Submit; cancel one running task with scancel; see it resubmitted; kill the orchestrator.
    let log1 = dir.join("first.log");
    let mut first = xtask(&args, &log1).spawn().expect("start xtask");
    let array = wait_for("a submitted array", Duration::from_secs(120), &mut first, &log1, || {
        submissions(&work).first().and_then(|s| s.0)
    });
    let index = wait_for("a running task", Duration::from_secs(120), &mut first, &log1, || {
        running_task(array)
    });
    let cancelled_key = submissions(&work)[0].1[index].clone();
    let status =
        slurm_command("scancel").arg(format!("{array}_{index}")).status().expect("scancel");
    assert!(status.success(), "scancel {array}_{index}");
    wait_for("the resubmission", Duration::from_secs(120), &mut first, &log1, || {
        let subs = submissions(&work);
        (subs.len() >= 2 && subs[1].0.is_some()).then_some(())
    });
    first.kill().expect("kill the orchestrator");
    let _ = first.wait();
    let before = submissions(&work);
    assert_eq!(before.len(), 2, "{before:?}");
    assert_eq!(before[1].1, vec![cancelled_key.clone()], "only the cancelled task is resubmitted");
    let log1_text = std::fs::read_to_string(&log1).unwrap_or_default();
    assert!(
        log1_text.contains("CANCELLED") && log1_text.contains("resubmitting it once"),
        "{log1_text}"
    );

    stage("cancelled, resubmitted and killed");
    // 2. The same command again: it follows both arrays instead of submitting the design again.
    let log2 = dir.join("second.log");
    let second = xtask(&args, &log2).status().expect("restart xtask");
    let log2_text = std::fs::read_to_string(&log2).unwrap_or_default();
    assert!(second.success(), "the restarted calibration failed:\n{log2_text}");
    assert!(log2_text.contains("picking up"), "{log2_text}");
    let after = submissions(&work);
    assert_eq!(&after[..2], &before[..], "the first two submissions changed");
    // Only the verification piles (new simulations) were submitted after the restart.
    let design_keys: Vec<&String> = before.iter().flat_map(|s| s.1.iter()).collect();
    for (id, keys) in &after[2..] {
        assert!(
            keys.iter().all(|k| !design_keys.contains(&k)),
            "array {id:?} resubmitted design piles"
        );
    }
    let submitted_twice: Vec<&String> = design_keys
        .iter()
        .copied()
        .filter(|k| design_keys.iter().filter(|j| j == &k).count() > 1)
        .collect();
    assert!(submitted_twice.iter().all(|k| **k == cancelled_key), "{submitted_twice:?}");

    stage("restarted run finished");
    // 3. Bit for bit what a local run of the same command gives.
    let slurm_summary =
        read_json(&out.join("summary.json")).expect("summary.json of the Slurm run");
    let (reference, reference_runs) = local_reference(&dir);
    if let Some(runs) = reference_runs {
        assert_eq!(
            finished_keys(&out.join("runs")),
            finished_keys(&runs),
            "different simulations than the local run"
        );
    }
    assert_eq!(
        comparable(slurm_summary.clone()),
        comparable(reference),
        "the Slurm run's summary differs from the local one"
    );

    stage("compared with the local run");
    // 4. Finishing locally what the cluster started: nothing is recomputed, same summary.
    let log3 = dir.join("local-finish.log");
    let local = xtask(&["calibrate", "--quick", "--out", out.to_str().expect("utf-8")], &log3)
        .status()
        .expect("local");
    let log3_text = std::fs::read_to_string(&log3).unwrap_or_default();
    assert!(local.success(), "{log3_text}");
    assert!(log3_text.contains("20 already in the store"), "{log3_text}");
    let again = read_json(&out.join("summary.json")).expect("summary.json");
    assert_eq!(comparable(again), comparable(slurm_summary));

    stage("finished locally");
    // 5. A task that fails on both attempts is reported with its job id and its log's tail.
    let failing = fake_binary(&dir, "failing-xtask", "echo \"deliberate failure of $*\"; exit 3");
    let out_fail = dir.join("out-fail");
    let log4 = dir.join("fail.log");
    let failed =
        xtask(&stand_in_args(&out_fail, None, &failing), &log4).status().expect("failing run");
    let log4_text = std::fs::read_to_string(&log4).unwrap_or_default();
    assert!(!failed.success(), "a calibration whose every task fails succeeded:\n{log4_text}");
    assert!(log4_text.contains("20 of 20 simulations failed on Slurm twice"), "{log4_text}");
    assert!(log4_text.contains("ended FAILED (exit code 3:0)"), "{log4_text}");
    assert!(log4_text.contains("| deliberate failure of run"), "no log tail in:\n{log4_text}");
    assert!(
        log4_text.contains("scenario-half-step.ron"),
        "the retry does not halve the step:\n{log4_text}"
    );

    stage("failures reported");
    // 6. Ctrl-C cancels the submitted array.
    let sleeping = fake_binary(&dir, "sleeping-xtask", "sleep 600");
    let work_int = dir.join("work-int");
    let log5 = dir.join("interrupt.log");
    let mut interrupted =
        xtask(&stand_in_args(&dir.join("out-int"), Some(&work_int), &sleeping), &log5)
            .spawn()
            .expect("start xtask");
    let array =
        wait_for("a submitted array", Duration::from_secs(120), &mut interrupted, &log5, || {
            submissions(&work_int).first().and_then(|s| s.0)
        });
    wait_for("a running task", Duration::from_secs(120), &mut interrupted, &log5, || {
        running_task(array)
    });
    let sent = Command::new("kill")
        .args(["-INT", &interrupted.id().to_string()])
        .status()
        .expect("kill -INT");
    assert!(sent.success());
    let status = interrupted.wait().expect("wait");
    let log5_text = std::fs::read_to_string(&log5).unwrap_or_default();
    assert!(!status.success(), "{log5_text}");
    assert!(log5_text.contains(&format!("scancel [{array}]")), "{log5_text}");
    let start = Instant::now();
    while queued(array) > 0 {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "array {array} still queued after Ctrl-C"
        );
        std::thread::sleep(Duration::from_millis(500));
    }
    stage("interrupted and cancelled");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A diagnosis small enough for the Slurm test: the self-test's tiny pile (2–3 s on one core),
/// nothing refitted, cohesion off and on, two seeds at the optimum, two conditions: 6 piles. Its
/// observations stand well above the default's piles, so the diagnosis has a gap to explain
/// (cohesion is named) and the whole statistical half runs, bootstrap included.
fn tiny_diagnosis(dir: &Path) -> (PathBuf, PathBuf) {
    let config = dir.join("tiny-diagnosis.ron");
    std::fs::write(
        &config,
        format!(
            r#"(
    name: "slurm-tiny",
    scenario: "{REPO}/data/diagnose/tiny.scenario.ron",
    calibrated: [(name: "c", parameter: RollingFriction("stalk", "stalk"), value: 0.2, bounds: (0.1, 0.3))],
    effects: [(effect: cohesion, range: Some((0.0, 2000.0)))],
    design: (calibrated_levels: 2, effect_levels: 2, refit_calibrated_with_effects: false, replicates: 2, seed: 11),
    measurement: (azimuths: 2, image_width_px: 800, band: (0.2, 0.8)),
)"#
        ),
    )
    .expect("diagnosis config");
    let observations = dir.join("tiny-observations.ron");
    std::fs::write(
        &observations,
        r#"ObservationsFile(name: "slurm-tiny", conditions: [
    (name: "base", changes: [], measured: (
        angle: Summary(unit: "deg", mean: 38.0, sd: 1.5, n: 3),
        height: Summary(unit: "mm", mean: 30.0, sd: 1.0, n: 3),
    )),
    (name: "low", changes: [OutletHeight(0.07)], measured: (
        angle: Summary(unit: "deg", mean: 36.0, sd: 1.5, n: 3),
        height: Summary(unit: "mm", mean: 28.0, sd: 1.0, n: 3),
    )),
])"#,
    )
    .expect("observations");
    (config, observations)
}

/// `diagnose --executor slurm` (issue #30): the diagnosis's piles go through the Slurm runner and
/// are measured here; its summary and design table are exactly those of the same diagnosis run
/// locally into a store of its own, and both stores hold the same simulations.
#[test]
#[ignore = "needs a running Slurm: .ci/run starts one and runs this with --ignored"]
fn diagnosis_through_slurm_matches_local() {
    let (_conf, _own) = slurm();
    let dir = temp_dir("diagnose");
    let (config, observations) = tiny_diagnosis(&dir);
    let path = |p: &Path| p.to_str().expect("utf-8 path").to_owned();
    let run = |out: &Path, store: &Path, executor: &[&str], log: &Path| {
        let mut args = vec![
            "diagnose".to_owned(),
            path(&observations),
            "--config".to_owned(),
            path(&config),
            "--out".to_owned(),
            path(out),
            "--store".to_owned(),
            path(store),
        ];
        args.extend(executor.iter().map(|a| (*a).to_owned()));
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let status = xtask(&args, log).status().expect("run xtask diagnose");
        let text = std::fs::read_to_string(log).unwrap_or_default();
        assert!(status.success(), "diagnose {executor:?} failed:\n{text}");
        text
    };
    let work = dir.join("work");
    let slurm_out = dir.join("slurm-out");
    let slurm_runs = dir.join("slurm-runs");
    let slurm_log = run(
        &slurm_out,
        &slurm_runs,
        &[
            "--executor",
            "slurm",
            "--time",
            "00:10:00",
            "--poll-interval",
            "1",
            "--workdir",
            &path(&work),
        ],
        &dir.join("slurm.log"),
    );
    assert!(slurm_log.contains("6 simulations, 0 already in the store"), "{slurm_log}");
    let submitted: usize = submissions(&work).iter().map(|s| s.1.len()).sum();
    assert!(submitted > 0, "nothing went through Slurm:\n{slurm_log}");
    let local_out = dir.join("local-out");
    let local_runs = dir.join("local-runs");
    run(&local_out, &local_runs, &[], &dir.join("local.log"));
    assert_eq!(finished_keys(&slurm_runs), finished_keys(&local_runs), "different simulations");
    // Every pile ran on Slurm (a task that failed once is submitted twice).
    assert!(submitted >= finished_keys(&slurm_runs).len(), "{submitted} tasks:\n{slurm_log}");
    let summary = |out: &Path| read_json(&out.join("summary.json")).expect("summary.json");
    assert_eq!(summary(&local_out)["top_effect"], "cohesion", "the tiny diagnosis names nothing");
    assert_eq!(
        comparable(summary(&slurm_out)),
        comparable(summary(&local_out)),
        "the Slurm diagnosis's summary differs from the local one"
    );
    let designs = |out: &Path| std::fs::read_to_string(out.join("designs.csv")).expect("designs");
    assert_eq!(designs(&slurm_out), designs(&local_out));
    let _ = std::fs::remove_dir_all(&dir);
}

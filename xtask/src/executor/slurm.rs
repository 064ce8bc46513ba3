//! The Slurm executor: pending simulations as one job array per submission, followed with
//! `squeue` (and `sacct`, or `scontrol` where the cluster keeps no accounting, for tasks that left
//! the queue), a failed or timed-out task resubmitted once, results moved into the result store.
//!
//! The working directory (on a file system the nodes share) holds:
//! - `tasks/<key>/scenario.ron`: a simulation, and its outputs once its task ran
//!   (`xtask run tasks/<key>/scenario.ron --out tasks/<key>`);
//! - `scripts/<job name>.sh`: the job script of each submission (from the template);
//! - `logs/<array id>_<index>.log`: each task's output;
//! - `submissions.json`: every submission's job name, array id and index → simulation map, written
//!   before and after each `sbatch`, so that an orchestrator killed and restarted with the same
//!   command follows the arrays it submitted instead of submitting again.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use dem_integrator::scenario::RunResult;
use serde::{Deserialize, Serialize};

use super::template::{Template, shell_quote};
use dem_calibrate::simulate::{self, PileJob};
use dem_calibrate::{JobRunner, Store};

/// How the tasks are submitted.
#[derive(Debug, Clone)]
pub struct SlurmOptions {
    /// `--partition`.
    pub partition: Option<String>,
    /// `--time` of one task.
    pub time: Option<String>,
    /// `--cpus-per-task`, also the task's thread count.
    pub cpus_per_task: usize,
    /// `--account`.
    pub account: Option<String>,
    /// The xtask binary the tasks run.
    pub xtask: PathBuf,
    /// Print the script and the sbatch command instead of submitting.
    pub dry_run: bool,
    /// Time between two looks at the queue.
    pub poll_interval: Duration,
}

/// Submits simulations to Slurm from a shared working directory.
#[derive(Debug)]
pub struct SlurmExecutor {
    workdir: PathBuf,
    template: Template,
    options: SlurmOptions,
}

/// Attempts per simulation: the first and one resubmission.
const ATTEMPTS: u32 = 2;
/// Lines of a failed task's log quoted in the report.
const LOG_TAIL_LINES: usize = 15;
/// Consecutive failed `squeue` calls tolerated (a busy controller) before giving up.
const QUEUE_ERRORS_TOLERATED: u32 = 5;
/// Polls a task that left the queue may take for its result to appear (a shared file system's
/// attribute cache can lag behind the node that wrote it) before it counts as failed.
const RESULT_GRACE_POLLS: u32 = 3;

/// Checks a Slurm time limit: `MM`, `MM:SS`, `HH:MM:SS`, `D-HH`, `D-HH:MM`, `D-HH:MM:SS`, or
/// `UNLIMITED`/`INFINITE`.
pub fn check_time_limit(t: &str) -> Result<()> {
    if t == "UNLIMITED" || t == "INFINITE" {
        return Ok(());
    }
    let (days, clock) = match t.split_once('-') {
        Some((d, rest)) => (Some(d), rest),
        None => (None, t),
    };
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    let parts: Vec<&str> = clock.split(':').collect();
    let ok = days.is_none_or(digits) && parts.len() <= 3 && parts.iter().all(|p| digits(p));
    if !ok {
        bail!("not a Slurm time limit (HH:MM:SS, D-HH:MM:SS, MM or UNLIMITED)");
    }
    Ok(())
}

/// The record of submissions in the working directory.
#[derive(Debug, Default, Serialize, Deserialize)]
struct Record {
    submissions: Vec<Submission>,
}

/// One `sbatch` of one job array.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Submission {
    /// The job name, unique to the submission (how it is found again when the orchestrator died
    /// between `sbatch` and writing its answer down).
    name: String,
    /// The array's job id, once sbatch answered.
    job_id: Option<u64>,
    /// The job script.
    script: PathBuf,
    /// Array index → simulation.
    tasks: Vec<TaskEntry>,
}

/// One array task.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct TaskEntry {
    /// Store key of the simulation.
    key: String,
    /// Its label (`point  7.1`).
    label: String,
    /// 1 for the first submission, 2 for the resubmission.
    attempt: u32,
    /// The scenario file the task runs.
    scenario: PathBuf,
    /// Its output directory.
    out: PathBuf,
    /// Whether the task's outcome has been dealt with (gathered, resubmitted, reported, or
    /// cancelled): a restarted orchestrator follows only open tasks.
    #[serde(default)]
    closed: bool,
}

/// A row of `squeue`.
#[derive(Debug, Clone, PartialEq)]
struct QueueRow {
    array_id: u64,
    index: usize,
    job_id: u64,
    state: String,
}

/// How a task that left the queue ended, as Slurm tells it.
#[derive(Debug, Clone, PartialEq)]
struct FinalState {
    job_id: Option<u64>,
    state: String,
    exit_code: String,
}

/// Where a followed task stands.
#[derive(Debug, Clone, PartialEq)]
enum Status {
    Pending,
    Running,
    Done,
    Failed,
}

/// A task being followed: its place in the record.
#[derive(Debug, Clone)]
struct Tracked {
    submission: usize,
    index: usize,
    status: Status,
    /// Polls since it left the queue without a result.
    missing: u32,
    /// Its own job id, as squeue last showed it running.
    job_id: Option<u64>,
}

impl Tracked {
    fn new(submission: usize, index: usize) -> Self {
        Self { submission, index, status: Status::Pending, missing: 0, job_id: None }
    }
}

impl SlurmExecutor {
    /// An executor working from `workdir` (created, and checked writable).
    pub fn new(workdir: &Path, template: Template, options: SlurmOptions) -> Result<Self> {
        let workdir = std::path::absolute(workdir)
            .with_context(|| format!("--workdir {}", workdir.display()))?;
        if workdir.to_string_lossy().chars().any(char::is_whitespace) {
            bail!(
                "--workdir {}: the path has white space, which #SBATCH lines cannot quote",
                workdir.display()
            );
        }
        for sub in ["tasks", "scripts", "logs"] {
            let dir = workdir.join(sub);
            std::fs::create_dir_all(&dir)
                .with_context(|| format!("--workdir: cannot create {}", dir.display()))?;
        }
        let probe = workdir.join(".write-probe");
        std::fs::write(&probe, b"ok")
            .with_context(|| format!("--workdir {} is not writable", workdir.display()))?;
        std::fs::remove_file(&probe).ok();
        Ok(Self { workdir, template, options })
    }

    /// The shared working directory.
    pub fn workdir(&self) -> &Path {
        &self.workdir
    }

    fn record_path(&self) -> PathBuf {
        self.workdir.join("submissions.json")
    }

    fn load_record(&self) -> Result<Record> {
        let path = self.record_path();
        match std::fs::read(&path) {
            Ok(bytes) => serde_json::from_slice(&bytes)
                .with_context(|| format!("reading the submission record {}", path.display())),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Record::default()),
            Err(e) => Err(e).with_context(|| format!("reading {}", path.display())),
        }
    }

    fn save_record(&self, record: &Record) -> Result<()> {
        let path = self.record_path();
        let tmp = path.with_extension("json.tmp");
        let bytes = serde_json::to_vec_pretty(record).context("serialising the record")?;
        std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
        std::fs::rename(&tmp, &path).with_context(|| format!("renaming to {}", path.display()))
    }

    /// Forgets the working directory's simulations (`--fresh`): cancels the open arrays of an
    /// earlier run and removes their task directories and the record.
    fn forget_submissions(&self) -> Result<()> {
        let record = self.load_record()?;
        let open: Vec<u64> = record
            .submissions
            .iter()
            .filter(|s| s.tasks.iter().any(|t| !t.closed))
            .filter_map(|s| s.job_id)
            .collect();
        if !open.is_empty() && !self.options.dry_run {
            eprintln!("--fresh: cancelling Slurm arrays {open:?} of an earlier run");
            scancel(&open)?;
        }
        let tasks = self.workdir.join("tasks");
        std::fs::remove_dir_all(&tasks).ok();
        std::fs::create_dir_all(&tasks).with_context(|| format!("creating {}", tasks.display()))?;
        std::fs::remove_file(self.record_path()).ok();
        Ok(())
    }

    /// Runs the jobs not in the store; see [`JobRunner::run`].
    fn run_batch(&self, store: &Store, jobs: &[PileJob]) -> Result<Option<Vec<RunResult>>> {
        // The pending simulations, each once, in the pipeline's order.
        let mut seen = BTreeSet::new();
        let pending: Vec<&PileJob> = jobs
            .iter()
            .filter(|job| !store.contains(&job.key) && seen.insert(job.key.as_str()))
            .collect();
        if self.options.dry_run {
            self.dry_run(store, &pending)?;
            return Ok(None);
        }
        if !pending.is_empty() {
            self.follow(store, &pending)?;
        }
        jobs.iter()
            .map(|job| {
                store.get::<RunResult>(&job.key)?.with_context(|| {
                    format!(
                        "{}: no result in {} after the Slurm run",
                        job.label,
                        store.dir(&job.key).display()
                    )
                })
            })
            .collect::<Result<Vec<_>>>()
            .map(Some)
    }

    /// A new task for `job`: its scenario file written into its task directory (and the store's
    /// standalone copy beside the result, as local runs keep it).
    fn new_task(
        &self,
        store: &Store,
        job: &PileJob,
        attempt: u32,
        half_step: bool,
    ) -> Result<TaskEntry> {
        let stored = simulate::write_scenario_file(store, job)?;
        let out = self.workdir.join("tasks").join(&job.key);
        std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
        let scenario = if half_step {
            let path = out.join("scenario-half-step.ron");
            simulate::write_scenario(&path, &simulate::half_step(&job.scenario), "")?;
            path
        } else {
            let path = out.join("scenario.ron");
            if path != stored {
                std::fs::copy(&stored, &path).with_context(|| {
                    format!("copying {} to {}", stored.display(), path.display())
                })?;
            }
            path
        };
        Ok(TaskEntry {
            key: job.key.clone(),
            label: job.label.clone(),
            attempt,
            scenario,
            out,
            closed: false,
        })
    }

    /// The job script of a submission.
    fn script(&self, name: &str, tasks: &[TaskEntry]) -> Result<String> {
        let o = &self.options;
        let mut directives = vec![
            format!("#SBATCH --job-name={name}"),
            format!("#SBATCH --output={}/logs/%A_%a.log", self.workdir.display()),
            format!("#SBATCH --chdir={}", self.workdir.display()),
            "#SBATCH --ntasks=1".to_owned(),
            format!("#SBATCH --cpus-per-task={}", o.cpus_per_task),
        ];
        if let Some(t) = &o.time {
            directives.push(format!("#SBATCH --time={t}"));
        }
        if let Some(p) = &o.partition {
            directives.push(format!("#SBATCH --partition={p}"));
        }
        if let Some(a) = &o.account {
            directives.push(format!("#SBATCH --account={a}"));
        }
        let list = |f: &dyn Fn(&TaskEntry) -> String| {
            tasks
                .iter()
                .enumerate()
                .map(|(i, t)| format!("  {} # {i}: {}", shell_quote(&f(t)), t.label.trim()))
                .collect::<Vec<_>>()
                .join("\n")
        };
        let values: BTreeMap<&str, String> = [
            ("directives", directives.join("\n")),
            ("scenarios", list(&|t| t.scenario.display().to_string())),
            ("outs", list(&|t| t.out.display().to_string())),
            ("xtask", shell_quote(&o.xtask.display().to_string())),
            ("cpus_per_task", o.cpus_per_task.to_string()),
            ("workdir", shell_quote(&self.workdir.display().to_string())),
            ("job_name", name.to_owned()),
        ]
        .into_iter()
        .collect();
        self.template.render(&values)
    }

    fn sbatch_args(script: &Path, tasks: usize) -> Vec<String> {
        vec![
            "--parsable".to_owned(),
            format!("--array=0-{}", tasks.saturating_sub(1)),
            script.display().to_string(),
        ]
    }

    /// `--dry-run`: writes the scenario files and the script, prints the script and the command.
    fn dry_run(&self, store: &Store, pending: &[&PileJob]) -> Result<()> {
        if pending.is_empty() {
            println!("# --dry-run: every simulation of this step is already in the store");
            return Ok(());
        }
        let tasks = pending
            .iter()
            .map(|job| self.new_task(store, job, 1, false))
            .collect::<Result<Vec<_>>>()?;
        let name = "peanut-dem-dry-run";
        let text = self.script(name, &tasks)?;
        let path = self.workdir.join("scripts").join(format!("{name}.sh"));
        std::fs::write(&path, &text).with_context(|| format!("writing {}", path.display()))?;
        println!("# --dry-run: the job script, written to {}:", path.display());
        println!("{text}");
        println!("# and the command that would submit it ({} tasks):", tasks.len());
        println!("sbatch {}", Self::sbatch_args(&path, tasks.len()).join(" "));
        Ok(())
    }

    /// Submits `tasks` as one job array, records it, and follows its tasks from now on (in
    /// `tracked`, replacing earlier attempts); returns its index in the record.
    fn submit(
        &self,
        record: &mut Record,
        tasks: Vec<TaskEntry>,
        tracked: &mut BTreeMap<String, Tracked>,
    ) -> Result<usize> {
        for (index, task) in tasks.iter().enumerate() {
            tracked.insert(task.key.clone(), Tracked::new(record.submissions.len(), index));
        }
        let stamp = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        let name = format!("peanut-dem-{:x}-{}", stamp & 0xffff_ffff, record.submissions.len());
        let script = self.workdir.join("scripts").join(format!("{name}.sh"));
        let text = self.script(&name, &tasks)?;
        std::fs::write(&script, &text).with_context(|| format!("writing {}", script.display()))?;
        let count = tasks.len();
        record.submissions.push(Submission { name, job_id: None, script: script.clone(), tasks });
        let at = record.submissions.len() - 1;
        // Recorded before sbatch runs: a kill in between leaves the job name to find it by.
        self.save_record(record)?;
        let args = Self::sbatch_args(&script, count);
        let output = run_slurm_command("sbatch", &args, Some(&self.workdir))?;
        let job_id = parse_sbatch(&output)
            .with_context(|| format!("sbatch {}: unexpected answer {output:?}", args.join(" ")))?;
        record.submissions[at].job_id = Some(job_id);
        self.save_record(record)?;
        Ok(at)
    }

    /// Submits what is not yet submitted, follows every task to its end, resubmits failures once,
    /// and moves finished results into the store.
    fn follow(&self, store: &Store, pending: &[&PileJob]) -> Result<()> {
        let mut record = self.load_record()?;
        self.find_unanswered(&mut record)?;
        let interrupt = Interrupt::install()?;

        // Pick up open tasks of earlier submissions; gather results that finished meanwhile.
        let mut tracked: BTreeMap<String, Tracked> = BTreeMap::new();
        let mut to_submit = Vec::new();
        let mut picked: BTreeSet<u64> = BTreeSet::new();
        let by_key: BTreeMap<&str, &PileJob> =
            pending.iter().map(|j| (j.key.as_str(), *j)).collect();
        for &job in pending {
            let key = job.key.as_str();
            let found = record.submissions.iter().enumerate().rev().find_map(|(s, sub)| {
                sub.tasks.iter().position(|t| t.key == key && !t.closed).map(|i| (s, i))
            });
            match found {
                Some((s, i)) => {
                    picked.extend(record.submissions[s].job_id);
                    tracked.insert(key.to_owned(), Tracked::new(s, i));
                }
                None => {
                    let dir = self.workdir.join("tasks").join(key);
                    if dir.join("result.json").is_file() {
                        gather(store, key, &dir)?;
                    } else {
                        to_submit.push(self.new_task(store, job, 1, false)?);
                    }
                }
            }
        }
        if !picked.is_empty() {
            eprintln!(
                "slurm: picking up {} simulations of the submitted arrays {picked:?} (from {})",
                tracked.len(),
                self.record_path().display()
            );
        }
        let total = tracked.len() + to_submit.len();
        if !to_submit.is_empty() {
            let s = self.submit(&mut record, to_submit, &mut tracked)?;
            let sub = &record.submissions[s];
            eprintln!(
                "slurm: submitted array {} ({} tasks, script {})",
                sub.job_id.unwrap_or(0),
                sub.tasks.len(),
                sub.script.display()
            );
        }

        let bar = dem_calibrate::progress::Meter::new(
            "slurm",
            "simulations done",
            total as u64,
            "{prefix:>12} [{bar:40}] {pos}/{len} done · {msg} [{elapsed}, ETA {eta}]",
        );
        let say = |line: String| bar.say(&line);
        let started = Instant::now();
        let mut failures: Vec<String> = Vec::new();
        let mut resubmitted = 0usize;
        let mut queue_errors = 0u32;
        let mut last_counts = String::new();
        let mut sacct_works = true;
        loop {
            if interrupt.fired() {
                let open: Vec<u64> = tracked
                    .values()
                    .filter(|t| matches!(t.status, Status::Pending | Status::Running))
                    .filter_map(|t| record.submissions[t.submission].job_id)
                    .collect::<BTreeSet<_>>()
                    .into_iter()
                    .collect();
                bar.abandon();
                if !open.is_empty() {
                    eprintln!("slurm: interrupted; scancel {open:?}");
                    scancel(&open)?;
                }
                for t in tracked.values() {
                    record.submissions[t.submission].tasks[t.index].closed = true;
                }
                self.save_record(&record)?;
                bail!(
                    "interrupted: the Slurm arrays {open:?} were cancelled; finished simulations are kept in {}",
                    store.dir("").display()
                );
            }
            let queue = match squeue() {
                Ok(rows) => {
                    queue_errors = 0;
                    rows
                }
                Err(e) => {
                    queue_errors += 1;
                    if queue_errors > QUEUE_ERRORS_TOLERATED {
                        return Err(e)
                            .context(format!("squeue failed {queue_errors} times in a row"));
                    }
                    say(format!("slurm: warning: {e:#} (retrying)"));
                    interrupt.sleep(self.options.poll_interval);
                    continue;
                }
            };
            let live: BTreeMap<(u64, usize), &QueueRow> =
                queue.iter().map(|r| ((r.array_id, r.index), r)).collect();
            let mut final_states: BTreeMap<u64, BTreeMap<usize, FinalState>> = BTreeMap::new();
            let mut retry: Vec<TaskEntry> = Vec::new();
            for t in tracked.values_mut() {
                if matches!(t.status, Status::Done | Status::Failed) {
                    continue;
                }
                let sub = &record.submissions[t.submission];
                let entry = &sub.tasks[t.index];
                let Some(array) = sub.job_id else { continue };
                if let Some(row) = live.get(&(array, t.index)) {
                    t.status = if is_pending(&row.state) {
                        Status::Pending
                    } else {
                        t.job_id = Some(row.job_id);
                        Status::Running
                    };
                    continue;
                }
                // Left the queue: finished when its result is there.
                if entry.out.join("result.json").is_file() {
                    gather(store, &entry.key, &entry.out).with_context(|| {
                        format!("{}: gathering {}", entry.label, entry.out.display())
                    })?;
                    t.status = Status::Done;
                    record.submissions[t.submission].tasks[t.index].closed = true;
                    continue;
                }
                let states = match final_states.entry(array) {
                    std::collections::btree_map::Entry::Occupied(o) => o.into_mut(),
                    std::collections::btree_map::Entry::Vacant(v) => {
                        v.insert(final_state_of(array, &mut sacct_works))
                    }
                };
                let state = states.get(&t.index).cloned();
                // A task that ended well is given a few polls for its result to show up.
                let completed = state.as_ref().is_none_or(|s| s.state == "COMPLETED");
                t.missing += 1;
                if completed && t.missing <= RESULT_GRACE_POLLS {
                    continue;
                }
                let state = state.unwrap_or(FinalState {
                    job_id: None,
                    state: "UNKNOWN (Slurm no longer reports it)".to_owned(),
                    exit_code: "?".to_owned(),
                });
                let task_id = format!("{array}_{}", t.index);
                let raw = state.job_id.or(t.job_id).map_or(String::new(), |j| format!(", job {j}"));
                let log = self.workdir.join("logs").join(format!("{task_id}.log"));
                let why = format!(
                    "{}: Slurm task {task_id}{raw} ended {} (exit code {}) without a result",
                    entry.label.trim(),
                    state.state,
                    state.exit_code
                );
                let entry = entry.clone();
                t.status = Status::Failed;
                record.submissions[t.submission].tasks[t.index].closed = true;
                if entry.attempt < ATTEMPTS {
                    say(format!("slurm: {why}; resubmitting it once"));
                    let job = by_key.get(entry.key.as_str()).copied().with_context(|| {
                        format!("{}: not among this run's simulations", entry.key)
                    })?;
                    // A non-zero exit is the engine's own error (a blow-up): the retry halves the
                    // step as a local run does. A timeout or a cancellation reruns it unchanged.
                    let half_step = state.state == "FAILED";
                    retry.push(self.new_task(store, job, entry.attempt + 1, half_step)?);
                } else {
                    let tail = log_tail(&log, LOG_TAIL_LINES);
                    failures.push(format!("{why}; log {}:\n{tail}", log.display()));
                    say(format!("slurm: {why}; not resubmitted again (log {})", log.display()));
                }
            }
            if !retry.is_empty() {
                resubmitted += retry.len();
                let s = self.submit(&mut record, retry, &mut tracked)?;
                let sub = &record.submissions[s];
                say(format!(
                    "slurm: resubmitted {} tasks as array {}",
                    sub.tasks.len(),
                    sub.job_id.unwrap_or(0)
                ));
            }
            self.save_record(&record)?;
            let count = |s: Status| tracked.values().filter(|t| t.status == s).count();
            let (p, r, d) = (count(Status::Pending), count(Status::Running), count(Status::Done));
            let failed_final = failures.len();
            let counts = format!(
                "pending {p} · running {r} · done {d} · failed {failed_final} (resubmitted {resubmitted})"
            );
            bar.set_message(counts.clone());
            bar.set_position(d as u64);
            if !dem_calibrate::progress::on_terminal() && counts != last_counts {
                eprintln!("slurm: {counts} [{:.0} s]", started.elapsed().as_secs_f64());
            }
            last_counts = counts;
            if p + r == 0 {
                break;
            }
            interrupt.sleep(self.options.poll_interval);
        }
        bar.finish();
        if !failures.is_empty() {
            bail!(
                "{} of {} simulations failed on Slurm twice (finished ones are in {}; rerun to retry):\n  {}",
                failures.len(),
                total,
                store.dir("").display(),
                failures.join("\n  ")
            );
        }
        Ok(())
    }

    /// Submissions recorded without an array id (the orchestrator died inside sbatch): found
    /// again by their job name, or dropped when Slurm has no job of that name.
    fn find_unanswered(&self, record: &mut Record) -> Result<()> {
        let mut changed = false;
        for sub in record.submissions.iter_mut().filter(|s| s.job_id.is_none()) {
            let args =
                ["--me", "--noheader", "--array", "--name", sub.name.as_str(), "--format=%F"];
            let out = run_slurm_command("squeue", &args, None)?;
            match out.lines().find_map(|l| l.trim().parse::<u64>().ok()) {
                Some(id) => {
                    eprintln!("slurm: found the submission {} as array {id}", sub.name);
                    sub.job_id = Some(id);
                }
                None => sub.tasks.iter_mut().for_each(|t| t.closed = true),
            }
            changed = true;
        }
        if changed {
            self.save_record(record)?;
        }
        Ok(())
    }
}

/// The Slurm executor as the pipelines see it. Its errors (anyhow, with their context) travel
/// through the library as [`dem_calibrate::Error::Runner`], their chain whole.
impl JobRunner for SlurmExecutor {
    fn run(
        &self,
        store: &Store,
        jobs: &[PileJob],
    ) -> dem_calibrate::Result<Option<Vec<RunResult>>> {
        self.run_batch(store, jobs).map_err(|e| dem_calibrate::Error::Runner(e.into()))
    }

    fn describe(&self) -> String {
        format!("as Slurm job arrays from {}", self.workdir().display())
    }

    fn forget(&self) -> dem_calibrate::Result<()> {
        self.forget_submissions().map_err(|e| dem_calibrate::Error::Runner(e.into()))
    }
}

/// Moves a finished task's outputs into the store; its `result.json` goes last, as the store's
/// marker, and leaves the task directory (so `--fresh` never finds it again there).
fn gather(store: &Store, key: &str, from: &Path) -> Result<()> {
    let to = store.dir(key);
    let result_path = from.join("result.json");
    let text = std::fs::read(&result_path)
        .with_context(|| format!("reading {}", result_path.display()))?;
    let result: RunResult = serde_json::from_slice(&text)
        .with_context(|| format!("{} is not an engine result", result_path.display()))?;
    if std::path::absolute(&to).ok() == std::path::absolute(from).ok() {
        store.put(key, &result)?;
        return Ok(());
    }
    std::fs::create_dir_all(&to).with_context(|| format!("creating {}", to.display()))?;
    for entry in std::fs::read_dir(from).with_context(|| format!("listing {}", from.display()))? {
        let entry = entry.with_context(|| format!("listing {}", from.display()))?;
        let name = entry.file_name();
        if name == "result.json" || name == "scenario.ron" || !entry.path().is_file() {
            continue;
        }
        move_file(&entry.path(), &to.join(&name))?;
    }
    store.put(key, &result)?;
    std::fs::remove_file(&result_path)
        .with_context(|| format!("removing the gathered {}", result_path.display()))?;
    Ok(())
}

/// Renames, or copies and removes across file systems.
fn move_file(from: &Path, to: &Path) -> Result<()> {
    if std::fs::rename(from, to).is_ok() {
        return Ok(());
    }
    std::fs::copy(from, to)
        .with_context(|| format!("copying {} to {}", from.display(), to.display()))?;
    std::fs::remove_file(from).with_context(|| format!("removing {}", from.display()))
}

fn log_tail(path: &Path, lines: usize) -> String {
    match std::fs::read_to_string(path) {
        Ok(text) => {
            let all: Vec<&str> = text.lines().collect();
            let start = all.len().saturating_sub(lines);
            all[start..].iter().map(|l| format!("    | {l}")).collect::<Vec<_>>().join("\n")
        }
        Err(e) => format!("    (no log: {e})"),
    }
}

/// Runs a Slurm client command; its standard output, or an error with its standard error.
fn run_slurm_command(
    program: &str,
    args: &[impl AsRef<std::ffi::OsStr>],
    cwd: Option<&Path>,
) -> Result<String> {
    let mut command = Command::new(program);
    command.args(args);
    if let Some(dir) = cwd {
        command.current_dir(dir);
    }
    let output = command.output().with_context(|| {
        format!("running {program}: is this a Slurm login node? (--executor local runs here)")
    })?;
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    if !output.status.success() {
        let stderr = String::from_utf8_lossy(&output.stderr);
        bail!("{program} failed ({}): {}", output.status, stderr.trim());
    }
    Ok(stdout)
}

fn squeue() -> Result<Vec<QueueRow>> {
    let out = run_slurm_command(
        "squeue",
        &["--me", "--noheader", "--array", "--format=%F|%K|%A|%T"],
        None,
    )?;
    Ok(parse_squeue(&out))
}

fn scancel(ids: &[u64]) -> Result<()> {
    let args: Vec<String> = ids.iter().map(u64::to_string).collect();
    run_slurm_command("scancel", &args, None).map(|_| ())
}

/// How each task of `array` that left the queue ended: `sacct` where the cluster keeps
/// accounting, `scontrol` (which remembers finished jobs for `MinJobAge`) where it does not.
fn final_state_of(array: u64, sacct_works: &mut bool) -> BTreeMap<usize, FinalState> {
    if *sacct_works {
        let id = array.to_string();
        let args = [
            "--noheader",
            "--parsable2",
            "--allocations",
            "--jobs",
            id.as_str(),
            "--format=JobID,JobIDRaw,State,ExitCode",
        ];
        match run_slurm_command("sacct", &args, None) {
            Ok(out) => {
                let states = parse_sacct(&out, array);
                if !states.is_empty() {
                    return states;
                }
            }
            // "Slurm accounting storage is disabled": no use asking again.
            Err(_) => *sacct_works = false,
        }
    }
    let id = array.to_string();
    run_slurm_command("scontrol", &["--oneliner", "show", "job", id.as_str()], None)
        .map(|out| parse_scontrol(&out, array))
        .unwrap_or_default()
}

fn is_pending(state: &str) -> bool {
    matches!(
        state,
        "PENDING" | "CONFIGURING" | "REQUEUED" | "REQUEUE_HOLD" | "REQUEUE_FED" | "RESV_DEL_HOLD"
    )
}

/// `sbatch --parsable` prints `<job id>` or `<job id>;<cluster>`.
fn parse_sbatch(output: &str) -> Option<u64> {
    output.trim().split(';').next()?.trim().parse().ok()
}

/// Rows of `squeue --array --format=%F|%K|%A|%T` (array id, index, job id, state);
/// lines that are not array tasks are skipped.
fn parse_squeue(output: &str) -> Vec<QueueRow> {
    output
        .lines()
        .filter_map(|line| {
            let mut cells = line.trim().split('|');
            let array_id = cells.next()?.parse().ok()?;
            let index = cells.next()?.parse().ok()?;
            let job_id = cells.next()?.parse().ok()?;
            let state = cells.next()?.to_owned();
            Some(QueueRow { array_id, index, job_id, state })
        })
        .collect()
}

/// `sacct --parsable2 --format=JobID,JobIDRaw,State,ExitCode` rows of `array`'s tasks
/// (`123_4|127|CANCELLED by 0|0:15`); pending ranges (`123_[5-9]`) and steps are skipped.
fn parse_sacct(output: &str, array: u64) -> BTreeMap<usize, FinalState> {
    let mut states = BTreeMap::new();
    for line in output.lines() {
        let cells: Vec<&str> = line.trim().split('|').collect();
        let [id, raw, state, exit, ..] = cells[..] else { continue };
        let Some((a, i)) = id.split_once('_') else { continue };
        let (Ok(a), Ok(i)) = (a.parse::<u64>(), i.parse::<usize>()) else { continue };
        if a != array {
            continue;
        }
        let state = state.split_whitespace().next().unwrap_or("").to_owned();
        states
            .insert(i, FinalState { job_id: raw.parse().ok(), state, exit_code: exit.to_owned() });
    }
    states
}

/// `scontrol --oneliner show job <array>`: one line per task, `JobId=… ArrayJobId=…
/// ArrayTaskId=… JobState=… ExitCode=…`; pending ranges (`ArrayTaskId=5-9`) are skipped.
fn parse_scontrol(output: &str, array: u64) -> BTreeMap<usize, FinalState> {
    let mut states = BTreeMap::new();
    for line in output.lines() {
        let fields: BTreeMap<&str, &str> =
            line.split_whitespace().filter_map(|token| token.split_once('=')).collect();
        let (Some(a), Some(i), Some(state)) =
            (fields.get("ArrayJobId"), fields.get("ArrayTaskId"), fields.get("JobState"))
        else {
            continue;
        };
        let (Ok(a), Ok(i)) = (a.parse::<u64>(), i.parse::<usize>()) else { continue };
        if a != array {
            continue;
        }
        states.insert(
            i,
            FinalState {
                job_id: fields.get("JobId").and_then(|j| j.parse().ok()),
                state: (*state).to_owned(),
                exit_code: fields.get("ExitCode").copied().unwrap_or("?").to_owned(),
            },
        );
    }
    states
}

/// Ctrl-C while following: a flag the loop reads (it then cancels the arrays); a second Ctrl-C
/// ends the process at once. Unregistered on drop, so Ctrl-C behaves as usual afterwards.
struct Interrupt {
    flag: Arc<AtomicBool>,
    ids: Vec<signal_hook::SigId>,
}

impl Interrupt {
    fn install() -> Result<Self> {
        use signal_hook::consts::SIGINT;
        let flag = Arc::new(AtomicBool::new(false));
        // The conditional shutdown must be registered first: it exits when the flag is already set.
        let ids = vec![
            signal_hook::flag::register_conditional_shutdown(SIGINT, 130, Arc::clone(&flag))
                .context("installing the Ctrl-C handler")?,
            signal_hook::flag::register(SIGINT, Arc::clone(&flag))
                .context("installing the Ctrl-C handler")?,
        ];
        Ok(Self { flag, ids })
    }

    fn fired(&self) -> bool {
        self.flag.load(Ordering::SeqCst)
    }

    /// Sleeps, waking early on Ctrl-C.
    fn sleep(&self, total: Duration) {
        let end = Instant::now() + total;
        while !self.fired() {
            let now = Instant::now();
            if now >= end {
                break;
            }
            std::thread::sleep((end - now).min(Duration::from_millis(100)));
        }
    }
}

impl Drop for Interrupt {
    fn drop(&mut self) {
        for id in self.ids.drain(..) {
            signal_hook::low_level::unregister(id);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sbatch_answers_parse() {
        assert_eq!(parse_sbatch("1234\n"), Some(1234));
        assert_eq!(parse_sbatch("1234;cluster-a\n"), Some(1234));
        assert_eq!(parse_sbatch("sbatch: error: Batch job submission failed"), None);
    }

    #[test]
    fn squeue_rows_parse_and_non_array_jobs_are_skipped() {
        let out = "7|0|8|RUNNING\n7|3|7|PENDING\n9|N/A|9|RUNNING\n";
        let rows = parse_squeue(out);
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[1], QueueRow { array_id: 7, index: 3, job_id: 7, state: "PENDING".into() });
    }

    /// The format sacct prints with accounting (slurmdbd); CI's Slurm has none, so this parser
    /// is checked here on the documented format rather than against a live sacct.
    #[test]
    fn sacct_rows_parse() {
        let out = "12_0|13|COMPLETED|0:0\n12_1|14|CANCELLED by 0|0:15\n12_2|15|TIMEOUT|0:0\n12_[3-5]|12|PENDING|0:0\n99_1|100|FAILED|1:0\n";
        let states = parse_sacct(out, 12);
        assert_eq!(states.len(), 3);
        assert_eq!(states[&1].state, "CANCELLED");
        assert_eq!(states[&1].job_id, Some(14));
        assert_eq!(states[&2].state, "TIMEOUT");
    }

    #[test]
    fn scontrol_lines_parse() {
        let out = "JobId=1 ArrayJobId=1 ArrayTaskId=4 JobName=t UserId=root(0) JobState=COMPLETED Reason=None ExitCode=0:0\n\
                   JobId=4 ArrayJobId=1 ArrayTaskId=2 JobName=t JobState=FAILED Reason=NonZeroExitCode ExitCode=3:0\n\
                   JobId=1 ArrayJobId=1 ArrayTaskId=5-9 JobState=PENDING\n";
        let states = parse_scontrol(out, 1);
        assert_eq!(states.len(), 2);
        assert_eq!(
            states[&2],
            FinalState { job_id: Some(4), state: "FAILED".into(), exit_code: "3:0".into() }
        );
    }

    #[test]
    fn time_limits_are_checked() {
        for ok in ["30", "10:00", "01:00:00", "2-00", "2-12:00:00", "UNLIMITED"] {
            assert!(check_time_limit(ok).is_ok(), "{ok}");
        }
        for bad in ["", "1h", "1:2:3:4", "-1", "a-01:00"] {
            assert!(check_time_limit(bad).is_err(), "{bad}");
        }
    }
}

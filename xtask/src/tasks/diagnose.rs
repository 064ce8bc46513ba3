//! `cargo xtask diagnose`: where the gap between a calibrated simulation and physical tests
//! lies, which unmodelled effect causes it, and how far it shrinks once that effect is added
//! (issue #8), a command line over [`dem_diagnose`], which has the method; this task writes the
//! reports (`diagnosis/report.rs`, `diagnosis/selftest_report.rs`).
//!
//! - `cargo xtask diagnose` diagnoses the study's own data (`data/observations/study.ron`: one
//!   condition, one angle) against the quick-profile calibration (`data/diagnose/study.ron`).
//! - `cargo xtask diagnose OBSERVATIONS.ron [--config DIAGNOSE.ron]` diagnoses other tests.
//! - `cargo xtask diagnose --selftest [--quick]` checks the diagnosis on synthetic tests whose
//!   effect is known (`data/diagnose/selftest.ron`).
//!
//! Output: `target/diagnose/<name>/` (or `--out DIR`): `report.md`, `summary.json`, plots.
//! Simulations are kept in the result store `target/diagnose/runs/` (or `--store DIR`), shared
//! by every diagnosis: a rerun recomputes nothing that finished. They run where `--executor`
//! says (this machine, or a Slurm cluster, as `calibrate`'s); the piles are measured here.

use std::path::PathBuf;

use anyhow::{Context, Result};

use crate::diagnosis::{report, selftest_report};
use crate::executor::ExecutorArgs;
use crate::tasks::calibrate::workspace_target;
use dem_calibrate::Store;
use dem_diagnose::{DiagnoseConfig, Options, SelftestSize, selftest};

/// The study's diagnosis: its own observations against the quick-profile calibration.
pub const STUDY_CONFIG_PATH: &str =
    concat!(env!("CARGO_MANIFEST_DIR"), "/../data/diagnose/study.ron");

/// The study's observations file.
pub const STUDY_OBSERVATIONS_PATH: &str =
    concat!(env!("CARGO_MANIFEST_DIR"), "/../data/observations/study.ron");

/// The self-test's configuration.
pub const SELFTEST_CONFIG_PATH: &str =
    concat!(env!("CARGO_MANIFEST_DIR"), "/../data/diagnose/selftest.ron");

/// Command-line arguments of `cargo xtask diagnose`.
#[derive(clap::Args, Debug, Default)]
pub struct Args {
    /// The observations file (RON); default: the study's own data.
    pub observations: Option<PathBuf>,
    /// The diagnosis configuration (RON); default `data/diagnose/study.ron`, or
    /// `data/diagnose/selftest.ron` with `--selftest`.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// A `cargo xtask calibrate` summary.json whose optimum replaces the configured calibrated
    /// values (matched by name).
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// Check the diagnosis on synthetic tests with a known effect.
    #[arg(long, conflicts_with = "observations")]
    pub selftest: bool,
    /// The small self-test (under 15 minutes on 2 cores).
    #[arg(long, requires = "selftest")]
    pub quick: bool,
    /// Output directory (default `target/diagnose/<name>/`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Result store (default `target/diagnose/runs/`).
    #[arg(long)]
    pub store: Option<PathBuf>,
    /// Forget every stored simulation of the store first.
    #[arg(long)]
    pub fresh: bool,
    /// Simulations run in parallel here, and piles measured at once (default: the number of
    /// cores).
    #[arg(long)]
    pub workers: Option<usize>,
    /// Where the simulations run (this machine, or a Slurm cluster).
    #[command(flatten)]
    pub executor: ExecutorArgs,
}

/// Runs the task.
pub fn run(args: Args) -> Result<()> {
    let config = args.config.clone().unwrap_or_else(|| {
        PathBuf::from(if args.selftest { SELFTEST_CONFIG_PATH } else { STUDY_CONFIG_PATH })
    });
    let name = DiagnoseConfig::load(&config)?.name;
    let root = workspace_target().join("diagnose");
    let out = args.out.clone().unwrap_or_else(|| {
        root.join(if args.selftest && args.quick { format!("{name}-quick") } else { name.clone() })
    });
    let store = args.store.clone().unwrap_or_else(|| root.join("runs"));
    let workers =
        args.workers.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let runner = args.executor.build(workers, &out.join("slurm"))?;
    if args.fresh {
        Store::open(&store)?.clear()?;
        runner.forget().context("--fresh")?;
    }
    let options =
        Options { config, calibration: args.calibration.clone(), measure_workers: workers };
    // Output and store must be writable before anything is simulated.
    Store::open(&out)?;
    let store = Store::open(&store)?;
    if args.selftest {
        let size = if args.quick { SelftestSize::Quick } else { SelftestSize::Full };
        let Some(run) =
            dry_run(dem_diagnose::selftest(&options, size, &out, runner.as_ref(), &store))?
        else {
            return Ok(());
        };
        for case in &run.cases {
            report::write(
                &case.dir,
                &run.setup,
                &run.plan,
                &run.piles,
                &case.diagnosis,
                &case.observations,
                0.0,
            )?;
        }
        let s = &run.summary;
        selftest_report::write(&out, s)?;
        println!("{}", selftest::confusion_table(s));
        println!(
            "true effect named first in {} of {} effect cases; null cases without a significant gap: {} of {}; median held-out shrink {}; {} simulations, {:.0} s",
            selftest::percent(s.accuracy),
            s.cases.iter().filter(|c| c.true_effect.is_some()).count(),
            s.null_cases_without_gap.0,
            s.null_cases_without_gap.1,
            s.median_held_out_shrink.map_or("–".into(), |m| format!("{:.0} %", 100.0 * m)),
            s.simulations,
            s.wall_s
        );
        let r = &s.parameter_recovery;
        println!(
            "refitted values within two standard errors of their truth: {} of {} ({}; target {})",
            r.recovered.0,
            r.recovered.1,
            r.share.map_or("–".into(), selftest::percent),
            selftest::percent(dem_diagnose::recovery::RECOVERY_TARGET)
        );
        println!("report: {}", out.join("report.md").display());
        return Ok(());
    }
    let observations =
        args.observations.clone().unwrap_or_else(|| PathBuf::from(STUDY_OBSERVATIONS_PATH));
    let Some(d) =
        dry_run(dem_diagnose::diagnose_file(&options, &observations, runner.as_ref(), &store))?
    else {
        return Ok(());
    };
    report::write(&out, &d.setup, &d.plan, &d.piles, &d.diagnosis, &d.observations, d.wall_s)?;
    for f in &d.diagnosis.findings {
        println!("- {f}");
    }
    println!("report: {}", out.join("report.md").display());
    Ok(())
}

/// A result of the library, `None` after a dry run (`--executor slurm --dry-run`: the runner
/// showed what it would submit and ran nothing, so there is nothing to diagnose).
fn dry_run<T>(result: dem_diagnose::Result<T>) -> Result<Option<T>> {
    match result {
        Ok(value) => Ok(Some(value)),
        Err(dem_diagnose::Error::DryRun(_)) => {
            eprintln!("--dry-run: nothing was submitted");
            Ok(None)
        }
        Err(e) => Err(e.into()),
    }
}

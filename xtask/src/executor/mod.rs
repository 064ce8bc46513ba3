//! Where simulations run, from the command line: `--executor local|slurm` and the Slurm options
//! build a [`dem_calibrate::JobRunner`] (issue #9).
//!
//! - `local` (the default) is the library's [`LocalWorkers`]: parallel workers on this machine.
//! - `slurm` is [`SlurmExecutor`]: each pending job becomes a scenario file under a shared working
//!   directory, all of them one Slurm job array whose tasks run this project's own binary
//!   (`xtask run <scenario.ron> --threads <cpus> --out <dir>`); the orchestrator follows the array
//!   with `squeue` (and `sacct`/`scontrol` for tasks that left the queue), resubmits a failed or
//!   timed-out task once, and moves finished results into the same store local runs use. It stays
//!   in xtask because its tasks run the xtask binary and its job template ships with it.
//!
//! Both keep the store's contract (a result under the key of its scenario), so a calibration can
//! start on a cluster and finish locally, or the reverse.

mod slurm;
mod template;

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use dem_calibrate::{JobRunner, LocalWorkers};

pub use slurm::{SlurmExecutor, SlurmOptions};

/// The executor flags of a task that runs simulations (`#[command(flatten)]` them into its
/// `Args`): `--executor local|slurm` and the Slurm options.
#[derive(clap::Args, Debug, Clone)]
pub struct ExecutorArgs {
    /// Where the simulations run: `local` (parallel workers here) or `slurm` (one job array
    /// per batch of pending simulations, submitted with sbatch).
    #[arg(long, value_enum, default_value_t = ExecutorKind::Local)]
    pub executor: ExecutorKind,
    /// Slurm partition (`sbatch --partition`); the cluster's default partition when absent.
    #[arg(long, help_heading = "Slurm executor")]
    pub partition: Option<String>,
    /// Time limit of one simulation task, `[D-]HH:MM:SS` (`sbatch --time`); the partition's
    /// default when absent.
    #[arg(long, help_heading = "Slurm executor")]
    pub time: Option<String>,
    /// CPUs of one simulation task (`sbatch --cpus-per-task`); the task runs that many threads.
    #[arg(long, default_value_t = 1, help_heading = "Slurm executor")]
    pub cpus_per_task: usize,
    /// Account charged for the tasks (`sbatch --account`).
    #[arg(long, help_heading = "Slurm executor")]
    pub account: Option<String>,
    /// Working directory on a file system that the cluster's nodes share: scenario files, job
    /// scripts, task logs and the submission record live there (default `<out>/slurm`).
    #[arg(long, help_heading = "Slurm executor")]
    pub workdir: Option<PathBuf>,
    /// Your own job-script template (modules, environment); see
    /// `xtask/src/executor/job-template.sh` for the `{{fields}}` it may use.
    #[arg(long, help_heading = "Slurm executor")]
    pub job_template: Option<PathBuf>,
    /// Write the scenario files and the job script, print the script and the sbatch command,
    /// and submit nothing.
    #[arg(long, help_heading = "Slurm executor")]
    pub dry_run: bool,
    /// The xtask binary the tasks run (default: this one, `std::env::current_exe()`); it must be
    /// reachable at this path on the compute nodes.
    #[arg(long, help_heading = "Slurm executor")]
    pub xtask_bin: Option<PathBuf>,
    /// Seconds between two looks at the queue.
    #[arg(long, default_value_t = 10.0, help_heading = "Slurm executor")]
    pub poll_interval: f64,
}

impl Default for ExecutorArgs {
    /// The command line's defaults: the local executor.
    fn default() -> Self {
        Self {
            executor: ExecutorKind::Local,
            partition: None,
            time: None,
            cpus_per_task: 1,
            account: None,
            workdir: None,
            job_template: None,
            dry_run: false,
            xtask_bin: None,
            poll_interval: 10.0,
        }
    }
}

/// The executors [`ExecutorArgs::executor`] can name.
#[derive(clap::ValueEnum, Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum ExecutorKind {
    /// Parallel workers on this machine.
    #[default]
    Local,
    /// A Slurm cluster, through sbatch/squeue/sacct/scancel.
    Slurm,
}

impl ExecutorArgs {
    /// Builds the runner these flags describe. `workers` is the local parallelism;
    /// `default_workdir` the Slurm working directory when `--workdir` is absent. Checks what can
    /// be checked before any simulation: the template parses, the working directory is
    /// writable, the binary exists, the Slurm options are well formed.
    pub fn build(&self, workers: usize, default_workdir: &Path) -> Result<Box<dyn JobRunner>> {
        let slurm_only = [
            ("--partition", self.partition.is_some()),
            ("--time", self.time.is_some()),
            ("--account", self.account.is_some()),
            ("--workdir", self.workdir.is_some()),
            ("--job-template", self.job_template.is_some()),
            ("--dry-run", self.dry_run),
            ("--xtask-bin", self.xtask_bin.is_some()),
        ];
        match self.executor {
            ExecutorKind::Local => {
                let given: Vec<&str> =
                    slurm_only.iter().filter(|(_, set)| *set).map(|(name, _)| *name).collect();
                if !given.is_empty() {
                    bail!("{} only apply to --executor slurm", given.join(", "));
                }
                Ok(Box::new(LocalWorkers::new(workers)))
            }
            ExecutorKind::Slurm => {
                if self.cpus_per_task == 0 {
                    bail!("--cpus-per-task must be at least 1");
                }
                if let Some(t) = &self.time {
                    slurm::check_time_limit(t).with_context(|| format!("--time {t:?}"))?;
                }
                if !(self.poll_interval.is_finite() && self.poll_interval > 0.0) {
                    bail!("--poll-interval must be a positive number of seconds");
                }
                let xtask = match &self.xtask_bin {
                    Some(p) => p.clone(),
                    None => std::env::current_exe()
                        .context("finding this binary for the tasks (give --xtask-bin)")?,
                };
                if !xtask.is_file() {
                    bail!("--xtask-bin {}: no such file", xtask.display());
                }
                let xtask = std::path::absolute(&xtask)
                    .with_context(|| format!("making {} absolute", xtask.display()))?;
                let template = match &self.job_template {
                    Some(path) => template::Template::from_file(path)?,
                    None => template::Template::default_template()?,
                };
                let workdir = self.workdir.clone().unwrap_or_else(|| default_workdir.to_owned());
                let options = SlurmOptions {
                    partition: self.partition.clone(),
                    time: self.time.clone(),
                    cpus_per_task: self.cpus_per_task,
                    account: self.account.clone(),
                    xtask,
                    dry_run: self.dry_run,
                    poll_interval: std::time::Duration::from_secs_f64(self.poll_interval),
                };
                Ok(Box::new(SlurmExecutor::new(&workdir, template, options)?))
            }
        }
    }
}

//! Where simulations run: the seam between a pipeline (the calibration, the diagnosis) and the
//! machines (issue #9).
//!
//! A pipeline hands a batch of [`PileJob`]s to a [`JobRunner`] and gets their engine results
//! back, in job order, from the result store. How they ran is the runner's business:
//! [`LocalWorkers`] runs them here, in parallel; xtask's Slurm runner submits them as job arrays
//! whose tasks run `xtask run` on a cluster. Every runner keeps the store's contract (a result
//! under the key of its scenario), so a calibration can start on a cluster and finish locally, or
//! the reverse.

use dem_integrator::scenario::RunResult;

use crate::error::Result;
use crate::simulate::{self, PileJob};
use crate::store::Store;

/// Runs batches of pile simulations against a result store.
pub trait JobRunner {
    /// Runs the `jobs` not yet in `store` and returns every job's result in job order (those
    /// already stored read back); `None` when the runner only showed what it would run (a dry
    /// run). Any failed simulation fails the batch, after the others have finished and been
    /// stored.
    fn run(&self, store: &Store, jobs: &[PileJob]) -> Result<Option<Vec<RunResult>>>;

    /// A line for the start of a run: where the simulations go.
    fn describe(&self) -> String;

    /// Forgets what the runner keeps besides the store, for a fresh start (Slurm: cancels the
    /// open arrays of an earlier run and clears its working directory's simulations).
    fn forget(&self) -> Result<()> {
        Ok(())
    }
}

/// Parallel simulations on this machine: `workers` at once, one thread each, with a progress
/// bar for the batch and one per running simulation (plain log lines when standard error is not
/// a terminal).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LocalWorkers {
    /// Simulations run at once (at least one is).
    pub workers: usize,
}

impl LocalWorkers {
    /// `workers` simulations at once (0 is taken as 1).
    pub fn new(workers: usize) -> Self {
        Self { workers: workers.max(1) }
    }

    /// As many simulations at once as this machine has cores.
    pub fn all_cores() -> Self {
        Self::new(std::thread::available_parallelism().map_or(1, |n| n.get()))
    }
}

impl JobRunner for LocalWorkers {
    fn run(&self, store: &Store, jobs: &[PileJob]) -> Result<Option<Vec<RunResult>>> {
        simulate::run_all(store, jobs, self.workers).map(Some)
    }

    fn describe(&self) -> String {
        format!("{} in parallel on this machine", self.workers)
    }
}

//! The sim-to-real diagnosis (`cargo xtask diagnose`, issue #8), as a library: where the gap
//! between a calibrated simulation and physical tests lies, which unmodelled effect causes it,
//! and how far it shrinks once that effect is added, scored on conditions the fit did not see.
//!
//! # Stages ([`diagnose_file`], in [`run`])
//! 1. **Observations** (`dem_calibrate::observations`, shared with the calibration's comparison
//!    with published runs): physical tests, their conditions (`dem_calibrate::changes`: what a
//!    condition changes in the base scenario) and what was measured, in SI
//!    (`dem_calibrate::units`).
//! 2. **Plan** ([`config`], [`effects`], [`pipeline`]): the configuration set up against its base
//!    scenario, the null model and one model per candidate effect, their designed simulations at
//!    every condition, deduplicated into jobs under their store keys.
//! 3. **Piles** ([`pipeline::run_and_measure`]): the jobs the store lacks through a
//!    [`JobRunner`] (`dem_calibrate::LocalWorkers` here, xtask's Slurm runner on a cluster), then
//!    every settled pile measured here ([`pipeline::PileValues`]).
//! 4. **Surrogates** (`surfaces`, [`surrogate`]): a response surface per condition, model and
//!    observable, with the simulations' repeat scatter.
//! 5. **Fits** (`models`, [`fit`], [`bootstrap`]): every model fitted to the observations,
//!    held-out scores, the model-form tests calibrated by redrawing the piles, the ranking.
//! 6. **Diagnosis** ([`analysis`], with `budget`, `next`, `findings` and [`design_gap`]): the
//!    gap budget, where the gap lies, the effects and how far each shrinks the gap, the next
//!    measurement, the findings in words: a [`Diagnosis`], which is `summary.json` when
//!    serialised.
//! 7. **Report**: the caller's (xtask writes `report.md`, `summary.json`, `designs.csv` and the
//!    plots from a [`Diagnosed`]).
//!
//! [`selftest()`] checks the method on synthetic tests whose effect is known ([`synthetic`]: piles
//! written as observations; [`recovery`]: the refitted values against their truths) and returns
//! a [`Selftest`]: its summary and each case's diagnosis, for the caller's reports.
//!
//! ```no_run
//! use std::path::{Path, PathBuf};
//! use dem_calibrate::{LocalWorkers, Store};
//! use dem_diagnose::{Options, diagnose_file};
//! # fn main() -> dem_diagnose::Result<()> {
//! let options = Options {
//!     config: PathBuf::from("data/diagnose/study.ron"),
//!     calibration: None,
//!     measure_workers: 2,
//! };
//! let store = Store::open(Path::new("target/diagnose/runs"))?;
//! let diagnosed = diagnose_file(
//!     &options,
//!     Path::new("data/observations/study.ron"),
//!     &LocalWorkers::all_cores(),
//!     &store,
//! )?;
//! for finding in &diagnosed.diagnosis.findings {
//!     println!("- {finding}");
//! }
//! # Ok(())
//! # }
//! ```
//!
//! # API boundary
//! The library reads the files it is pointed at (the configuration, its base scenario, the
//! observations, a calibrate `summary.json`) and writes only into the result store (each pile's
//! simulation, through the runner, and its measured values beside it) and, for the self-test,
//! each case's synthetic observations file under the directory it is given, which the diagnosis
//! then reads back as it would a real one. Errors are one [`Error`] type whose messages name the
//! file, line and column, the field, the condition or the pile; nothing panics on user input.
//! Progress goes to standard error.

pub mod analysis;
pub mod bootstrap;
mod budget;
pub mod config;
pub mod design_gap;
pub mod effects;
pub mod error;
mod findings;
pub mod fit;
#[cfg(test)]
pub mod mock;
mod models;
mod next;
pub mod pipeline;
pub mod recovery;
pub mod run;
pub mod selftest;
mod surfaces;
pub mod surrogate;
pub mod synthetic;

pub use analysis::Diagnosis;
pub use config::DiagnoseConfig;
pub use dem_calibrate::JobRunner;
pub use error::{Error, Result};
pub use run::{Diagnosed, Options, diagnose_file};
pub use selftest::{CaseDiagnosis, Selftest, SelftestSize, SelftestSummary, selftest};

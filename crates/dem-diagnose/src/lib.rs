//! The sim-to-real diagnosis (`cargo xtask diagnose`, issue #8), as a library: where the gap
//! between a calibrated simulation and physical tests lies, which unmodelled effect causes it,
//! and how far it shrinks once that effect is added, scored on conditions the fit did not see.
//!
//! The layers, each in its module:
//! - `dem_calibrate::observations`: the observations file (physical tests: conditions and what
//!   was measured, with units, `dem_calibrate::units`), shared with the calibration's comparison
//!   with published runs, which is why it lives in the library;
//! - `dem_calibrate::changes`: what a condition changes in the base scenario (named changes and
//!   any field by its path);
//! - [`effects`]: the library of candidate unmodelled effects;
//! - [`config`]: the diagnosis configuration;
//! - [`pipeline`]: the models, their designed simulations per condition, running and measuring
//!   them;
//! - [`surrogate`]: response surfaces per condition and observable;
//! - [`fit`]: weighted least squares of the parameters, held-out scores, ranking;
//! - [`bootstrap`]: what margin noise alone gives, surrogates redrawn with the piles;
//! - [`analysis`]: the budget, where the gap lies, the effects, the next measurement, findings;
//!   [`design_gap`]: where it lies across a design box, when the conditions are a design's runs;
//! - [`run`]: one observations file end to end; [`selftest`]: synthetic tests with a known
//!   effect, and [`recovery`] of the values it refits; [`synthetic`]: simulated piles written
//!   as observations.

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
pub use error::{Error, Result};
pub use run::{Diagnosed, Options, diagnose_file};
pub use selftest::{CaseDiagnosis, Selftest, SelftestSize, SelftestSummary, selftest};

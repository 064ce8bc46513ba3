//! The calibration of DEM contact parameters against a physical angle-of-repose test, as a
//! library: what `cargo xtask calibrate` runs, callable from Rust.
//!
//! # Pipeline ([`calibrate()`], in [`pipeline`])
//! 1. **Design** ([`config`], dem-stats): the central composite design of the configuration's
//!    factors, each a pair coefficient of the base scenario.
//! 2. **Scenarios and jobs** ([`simulate`]): one standalone scenario per design point and repeat
//!    (the factors set, a seed of its own), a [`simulate::PileJob`] under the SHA-256 of that
//!    scenario in the result [`Store`].
//! 3. **Simulation** ([`runner`]): a [`JobRunner`] runs the jobs the store lacks —
//!    [`LocalWorkers`] here, in parallel; xtask's Slurm runner on a cluster.
//! 4. **Measurement** ([`simulate::measure`]): each settled pile rendered as silhouettes from
//!    several azimuths and measured by dem-repose, the code that reads the physical photos, with
//!    the geometric angle of the surface spheres beside it.
//! 5. **Analysis** ([`analysis`], dem-stats): the response surface, its ANOVA, and the
//!    desirability optimum for the physical angle.
//! 6. **Verification**: the optimum simulated again, `verification_repeats` times.
//! 7. **Comparison** ([`comparison`]): the responses against published runs of an observations
//!    file ([`observations`], [`changes`], [`units`]), run by run, and the gap fitted over the
//!    design.
//!
//! The result is a [`Calibration`]: a typed value that is `summary.json` when serialised.
//! [`Plan`] runs the same pipeline in stages (plan, simulate, finish), for a caller that stops
//! after a dry run or after the design piles; [`analyse_responses`] is steps 5 and 7 alone on
//! responses read from a CSV.
//!
//! ```no_run
//! use dem_calibrate::{CalibrateOptions, CalibrationConfig, LocalWorkers, Store, calibrate};
//! # fn main() -> dem_calibrate::Result<()> {
//! let path = std::path::Path::new("data/calibration/default.ron");
//! let config = CalibrationConfig::load(path)?;
//! let store = Store::open(std::path::Path::new("target/my-calibration/runs"))?;
//! let calibration =
//!     calibrate(&config, &LocalWorkers::all_cores(), &store, &CalibrateOptions::new(path, "quick"))?;
//! println!("optimum {:?} → {:.2}°", calibration.optimum.actual, calibration.optimum.predicted_deg);
//! # Ok(())
//! # }
//! ```
//!
//! # API boundary
//! The library reads the configuration, scenario and observations files it is pointed at and
//! writes only into the result store (each simulation's directory: its `scenario.ron`, the
//! engine's outputs, `result.json`) and, when [`CalibrateOptions::out`] is given, the
//! verification overlays and VTU copies under it. The report (`report.md`, `summary.json`, plots)
//! is the caller's: xtask writes it from the [`Calibration`]. Errors are one [`Error`] type whose
//! messages name the file, line and column, the field or the condition; nothing panics on user
//! input. Simulations print progress to standard error (a bar on a terminal, plain lines
//! elsewhere: [`progress`]).

pub mod analysis;
pub mod changes;
pub mod comparison;
pub mod config;
pub mod error;
pub mod observations;
pub mod pipeline;
pub mod progress;
pub mod ron_file;
pub mod runner;
pub mod simulate;
mod stats_serde;
pub mod store;
pub mod summary;
#[cfg(test)]
mod testing;
pub mod units;

pub use config::CalibrationConfig;
pub use error::{Error, Result};
pub use pipeline::{
    CalibrateOptions, Plan, Responses, analyse_responses, calibrate, read_responses,
};
pub use runner::{JobRunner, LocalWorkers};
pub use store::Store;
pub use summary::{Calibration, DesignRow, Verification};

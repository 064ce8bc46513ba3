//! The one error type of the calibration library.
//!
//! Messages are written for the person who wrote the input: they name the file, line and column,
//! the field (``field `path` ``), the condition or the pile. An error about something else keeps
//! that error as its [`source`](std::error::Error::source), so that printing the chain
//! (`anyhow`'s `{:#}`, or [`chain`]) reads `what was being done: why it failed`.

use std::fmt::Display;
use std::path::PathBuf;

/// What can go wrong in a calibration.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Input refused: a configuration, observations or responses file, a condition's change, a
    /// value out of range. The message says where (`file:line:column`, ``field `path` ``,
    /// ``condition `name` ``) and what would be accepted.
    #[error("{0}")]
    Invalid(String),
    /// A file or directory could not be read or written.
    #[error("{context}")]
    Io {
        /// What was being done (`reading …`, `writing …`).
        context: String,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A value could not be written or read as JSON (the result store, a scenario's tree).
    #[error("{context}")]
    Json {
        /// What was being done.
        context: String,
        /// serde_json's error.
        #[source]
        source: serde_json::Error,
    },
    /// A value could not be written as RON (a standalone scenario, an observations file).
    #[error("{context}")]
    Ron {
        /// What was being done.
        context: String,
        /// ron's error.
        #[source]
        source: ron::Error,
    },
    /// A cell of a file the engine wrote (`final.csv`) is not a number.
    #[error("{context}")]
    Number {
        /// The file, line and cell.
        context: String,
        /// The parser's error.
        #[source]
        source: std::num::ParseFloatError,
    },
    /// An image could not be written (a silhouette's overlay).
    #[error("{context}")]
    Image {
        /// What was being done.
        context: String,
        /// The image crate's error.
        #[source]
        source: image::ImageError,
    },
    /// A statistical step failed (the fit, the optimiser).
    #[error("{context}")]
    Stats {
        /// What was being done.
        context: String,
        /// dem-stats' error.
        #[source]
        source: dem_stats::StatsError,
    },
    /// The engine refused a scenario or a run failed (a blow-up, a bad checkpoint); the
    /// engine's message, whole.
    #[error("{0}")]
    Engine(String),
    /// A settled pile that cannot be measured: nothing on the plate, or no silhouette with
    /// enough edge pixels on both flanks. A study can go on without that pile's angle.
    #[error("{0}")]
    Unmeasurable(String),
    /// Some simulations of a batch failed; the others finished and are kept in the store.
    #[error(
        "{} of {total} simulations failed (finished ones are kept in {}; rerun to retry):\n  {}",
        failures.len(),
        store.display(),
        failures.join("\n  ")
    )]
    SimulationsFailed {
        /// Jobs in the batch.
        total: usize,
        /// The store's directory.
        store: PathBuf,
        /// `label: error` of each failed job.
        failures: Vec<String>,
    },
    /// A runner ran nothing (a dry run) where results were needed; names the piles.
    #[error("the {0} ran in a dry run")]
    DryRun(String),
    /// An error of a [`JobRunner`](crate::runner::JobRunner) defined outside this crate (xtask's
    /// Slurm runner), its chain kept.
    #[error(transparent)]
    Runner(Box<dyn std::error::Error + Send + Sync>),
    /// What was being done when another error happened.
    #[error("{context}")]
    Context {
        /// What was being done (`point  7.1 (…/runs/<key>)`, ``field `compare_with` ``).
        context: String,
        /// The error.
        #[source]
        source: Box<Error>,
    },
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// An error and its sources as one line, `outer: inner: root` (what `anyhow` prints for
/// `{:#}`), for messages that quote another error.
pub fn chain(error: &(dyn std::error::Error + 'static)) -> String {
    let mut text = error.to_string();
    let mut source = error.source();
    while let Some(cause) = source {
        text.push_str(": ");
        text.push_str(&cause.to_string());
        source = cause.source();
    }
    text
}

/// Errors that can be wrapped with what was being done when they happened.
pub(crate) trait Wrap {
    /// The error with `context` in front.
    fn wrap(self, context: String) -> Error;
}

impl Wrap for Error {
    fn wrap(self, context: String) -> Error {
        Error::Context { context, source: Box::new(self) }
    }
}

impl Wrap for std::io::Error {
    fn wrap(self, context: String) -> Error {
        Error::Io { context, source: self }
    }
}

impl Wrap for serde_json::Error {
    fn wrap(self, context: String) -> Error {
        Error::Json { context, source: self }
    }
}

impl Wrap for ron::Error {
    fn wrap(self, context: String) -> Error {
        Error::Ron { context, source: self }
    }
}

impl Wrap for std::num::ParseFloatError {
    fn wrap(self, context: String) -> Error {
        Error::Number { context, source: self }
    }
}

impl Wrap for image::ImageError {
    fn wrap(self, context: String) -> Error {
        Error::Image { context, source: self }
    }
}

impl Wrap for dem_stats::StatsError {
    fn wrap(self, context: String) -> Error {
        Error::Stats { context, source: self }
    }
}

/// `.context(…)` and `.with_context(|| …)` on results and options, as `anyhow` has them: the
/// error keeps its source, and a missing option becomes [`Error::Invalid`] with the message.
pub(crate) trait Context<T> {
    /// Wraps the error (or the absence) with `context`.
    fn context(self, context: impl Display) -> Result<T>;
    /// Wraps the error (or the absence) with the context `f` makes, only when there is one.
    fn with_context<C: Display>(self, f: impl FnOnce() -> C) -> Result<T>;
}

impl<T, E: Wrap> Context<T> for std::result::Result<T, E> {
    fn context(self, context: impl Display) -> Result<T> {
        self.map_err(|e| e.wrap(context.to_string()))
    }

    fn with_context<C: Display>(self, f: impl FnOnce() -> C) -> Result<T> {
        self.map_err(|e| e.wrap(f().to_string()))
    }
}

impl<T> Context<T> for Option<T> {
    fn context(self, context: impl Display) -> Result<T> {
        self.ok_or_else(|| Error::Invalid(context.to_string()))
    }

    fn with_context<C: Display>(self, f: impl FnOnce() -> C) -> Result<T> {
        self.ok_or_else(|| Error::Invalid(f().to_string()))
    }
}

/// Returns [`Error::Invalid`] with a formatted message (the crate's `bail!`).
macro_rules! bail {
    ($($message:tt)*) => {
        return Err($crate::Error::Invalid(format!($($message)*)))
    };
}
pub(crate) use bail;

/// [`Error::Invalid`] with a formatted message (the crate's `anyhow!`).
macro_rules! invalid {
    ($($message:tt)*) => {
        $crate::Error::Invalid(format!($($message)*))
    };
}
pub(crate) use invalid;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_chain_reads_outer_to_root() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let e: Result<()> = Err(io).context("reading x.ron");
        let e = e.context("profile \"quick\"").unwrap_err();
        assert_eq!(chain(&e), "profile \"quick\": reading x.ron: no such file");
        assert_eq!(e.to_string(), "profile \"quick\"");
    }
}

//! The one error type of the diagnosis library.
//!
//! Messages are written for the person who wrote the input: they name the file, line and column,
//! the field (``field `design.replicates` ``), the condition, the effect or the pile. An error
//! about something else keeps that error as its [`source`](std::error::Error::source), so that
//! printing the chain (`anyhow`'s `{:#}`, or [`dem_calibrate::error::chain`]) reads `what was
//! being done: why it failed`, as it did when the diagnosis was xtask's and its errors anyhow's.

use std::fmt::Display;

/// What can go wrong in a diagnosis.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Input refused: a configuration, its base scenario, an effect's range, a condition the base scenario cannot
    /// express, a noise specification. The message says where (`file:line:column`,
    /// ``field `path` ``, ``condition `name` ``, `effect name`) and what would be accepted.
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
    /// A value could not be written or read as JSON (a calibrate summary, a pile's cached
    /// values).
    #[error("{context}")]
    Json {
        /// What was being done.
        context: String,
        /// serde_json's error.
        #[source]
        source: serde_json::Error,
    },
    /// The calibration library failed: a configuration or observations file it read, the result
    /// store, a simulation, a runner (its message names the file and field, or the pile).
    #[error(transparent)]
    Calibrate(#[from] dem_calibrate::Error),
    /// The threads that measure the piles could not be started.
    #[error("{context}")]
    Workers {
        /// What was being started.
        context: String,
        /// rayon's error.
        #[source]
        source: rayon::ThreadPoolBuildError,
    },
    /// Some finished piles could not be measured (their store is unreadable, or a pile is
    /// missing); the others are measured and cached.
    #[error("{} piles could not be measured:\n  {}", failures.len(), failures.join("\n  "))]
    Unmeasured {
        /// `label: error` of each pile.
        failures: Vec<String>,
    },
    /// A runner ran nothing (a dry run) where the piles' results were needed; names them.
    #[error("the {0} ran in a dry run")]
    DryRun(String),
    /// What was being done when another error happened.
    #[error("{context}")]
    Context {
        /// What was being done (`effect cohesion`, ``…, field `candidates` ``).
        context: String,
        /// The error.
        #[source]
        source: Box<Error>,
    },
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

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

impl Wrap for dem_calibrate::Error {
    fn wrap(self, context: String) -> Error {
        Error::Calibrate(self).wrap(context)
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

impl Wrap for rayon::ThreadPoolBuildError {
    fn wrap(self, context: String) -> Error {
        Error::Workers { context, source: self }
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

/// Returns [`Error::Invalid`] with a formatted message (the crate's `bail!`), converted into the
/// function's error type (so that a test returning a boxed error can use it too).
macro_rules! bail {
    ($($message:tt)*) => {
        return Err($crate::Error::Invalid(format!($($message)*)).into())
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
    use dem_calibrate::error::chain;

    /// The chain reads as anyhow's `{:#}` did: each context, then the root, joined by `: `.
    #[test]
    fn the_chain_reads_outer_to_root() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let e: Result<()> = Err(io).context("reading x.json");
        let e = e.context("the calibration summary").unwrap_err();
        assert_eq!(chain(&e), "the calibration summary: reading x.json: no such file");
        let missing: Result<()> = None.context("no `selftest` section");
        assert_eq!(missing.map_err(|e| chain(&e)), Err("no `selftest` section".into()));
    }
}

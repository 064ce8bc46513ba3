//! Reading RON files (configurations, observations) so that every syntax or schema error names
//! the file, the 1-based line and column, and ron's message: `path:line:column: message`.
//!
//! Callers choose the [`ron::Options`]: [`options`] for the plain format, [`implicit_some`]
//! where optional fields may be written without `Some(…)`.

use std::path::Path;

use anyhow::{Context, Result};
use serde::de::DeserializeOwned;

/// The plain RON options (what `ron::from_str` uses).
pub fn options() -> ron::Options {
    ron::Options::default()
}

/// RON options that accept an optional field's value without `Some(…)` (and still with it).
pub fn implicit_some() -> ron::Options {
    ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
}

/// Parses RON `text`; an error reads `origin:line:column: message` (`origin` is usually the
/// file's path as displayed).
pub fn parse<T: DeserializeOwned>(text: &str, origin: &str, options: &ron::Options) -> Result<T> {
    options.from_str(text).map_err(|e| {
        anyhow::anyhow!("{origin}:{}:{}: {}", e.span.start.line, e.span.start.col, e.code)
    })
}

/// Reads and parses the RON file at `path`. A file that cannot be read is an error saying
/// "reading the `what` `path`"; a parse error names `path:line:column` (see [`parse`]).
pub fn load<T: DeserializeOwned>(path: &Path, what: &str, options: &ron::Options) -> Result<T> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading the {what} {}", path.display()))?;
    parse(&text, &path.display().to_string(), options)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Probe {
        a: u32,
        #[serde(default)]
        b: Option<u32>,
    }

    #[test]
    fn errors_name_origin_line_and_column() {
        let e = parse::<Probe>("(\n    a: 1,\n    c: 2,\n)", "x.ron", &options()).unwrap_err();
        let e = format!("{e:#}");
        assert!(e.starts_with("x.ron:3:"), "{e}");
        assert!(e.contains('c'), "{e}");
    }

    #[test]
    fn implicit_some_accepts_bare_and_wrapped_options() -> Result<()> {
        assert_eq!(parse::<Probe>("(a: 1, b: 2)", "x", &implicit_some())?.b, Some(2));
        assert_eq!(parse::<Probe>("(a: 1, b: Some(2))", "x", &implicit_some())?.b, Some(2));
        assert!(parse::<Probe>("(a: 1, b: 2)", "x", &options()).is_err());
        Ok(())
    }

    #[test]
    fn an_unreadable_file_is_named() {
        let path = Path::new("/nonexistent/dir/missing.ron");
        let e = format!("{:#}", load::<Probe>(path, "probe file", &options()).unwrap_err());
        assert!(e.starts_with("reading the probe file /nonexistent/dir/missing.ron"), "{e}");
    }
}

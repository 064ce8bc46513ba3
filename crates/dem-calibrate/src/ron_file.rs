//! Reading RON files (configurations, observations) so that every syntax or schema error names
//! the file, the 1-based line and column, and ron's message: `path:line:column: message`.
//!
//! Callers choose the [`ron::Options`]: [`options`] for the plain format, [`implicit_some`]
//! where optional fields may be written without `Some(…)`.

use std::path::Path;

use serde::de::DeserializeOwned;

use crate::error::{Context, Result, chain, invalid};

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
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    options
        .from_str(text)
        .map_err(|e| invalid!("{origin}:{}:{}: {}", e.span.start.line, e.span.start.col, e.code))
}

/// The steps of a dotted field path as the configuration checks name fields (`factors[1].low`,
/// `profiles.quick`, `target.sd_deg`): a name after a dot is a struct field, except that a name
/// after `map_fields` (the fields that are maps keyed by strings) is a map key; `[i]` is a list
/// element.
fn steps<'a>(path: &'a str, map_fields: &[&str]) -> Vec<dem_integrator::scenario::Step<'a>> {
    use dem_integrator::scenario::Step;
    let mut steps = Vec::new();
    let mut previous: Option<&str> = None;
    for part in path.split('.') {
        let (name, indices) = part.split_once('[').map_or((part, ""), |(n, rest)| (n, rest));
        if !name.is_empty() {
            let step = if previous.is_some_and(|p| map_fields.contains(&p)) {
                Step::Key(name)
            } else {
                Step::Field(name)
            };
            steps.push(step);
            previous = Some(name);
        }
        for index in indices.split('[') {
            if let Ok(i) = index.trim_end_matches(']').parse::<usize>() {
                steps.push(Step::Item(i));
                previous = None;
            }
        }
    }
    steps
}

/// `message` located in the RON `text` it is about: a message naming a field as
/// ``field `path` `` (the convention of the configuration checks) gets the line and column of
/// that field, `origin:line:column: message`; any other, or a field the text does not show,
/// `origin: message`. `map_fields` are the fields that are maps with string keys.
pub fn locate(text: &str, origin: &str, message: &str, map_fields: &[&str]) -> String {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let path = message
        .split_once("field `")
        .and_then(|(_, rest)| rest.split_once('`'))
        .map(|(path, _)| path);
    let position = path.and_then(|path| {
        let steps = steps(path, map_fields);
        dem_integrator::scenario::ron_position(text, &steps)
    });
    match position {
        Some((line, column)) => format!("{origin}:{line}:{column}: {message}"),
        None => format!("{origin}: {message}"),
    }
}

/// Reads, parses and checks the RON file at `path`. A file that cannot be read is an error saying
/// "reading the `what` `path`"; a parse error names `path:line:column` (see [`parse`]); then
/// `check` runs, and its error (a message naming ``field `path` ``, with its sources) is located
/// by [`locate`]. `check` may return any error type, so that a caller with its own errors (xtask's
/// diagnosis configuration, with anyhow) shares the locating.
pub fn load_checked<T: DeserializeOwned, E>(
    path: &Path,
    what: &str,
    options: &ron::Options,
    map_fields: &[&str],
    check: impl FnOnce(&T) -> Result<(), E>,
) -> Result<T>
where
    E: Into<Box<dyn std::error::Error + Send + Sync>>,
{
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading the {what} {}", path.display()))?;
    let origin = path.display().to_string();
    let value: T = parse(&text, &origin, options)?;
    check(&value).map_err(|e| {
        let message = chain(e.into().as_ref());
        invalid!("{}", locate(&text, &origin, &message, map_fields))
    })?;
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Error;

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
        let e = chain(&e);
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
        let e = load_checked::<Probe, Error>(path, "probe file", &options(), &[], |_| Ok(()));
        let e = chain(&e.unwrap_err());
        assert!(e.starts_with("reading the probe file /nonexistent/dir/missing.ron"), "{e}");
    }
}

//! Where a value is written: the 1-based line and column of a needle or of a value reached by
//! field names and list indices in a RON text, for errors that point into the scenario file.

use super::ron_spans;

/// 1-based line and column of the first occurrence of `needle` in `text` (1, 1 if absent).
pub(super) fn locate(text: &str, needle: &str) -> (usize, usize) {
    text.find(needle).map_or((1, 1), |offset| line_column(text, offset))
}

/// 1-based line and column (in characters) of byte `offset` of `text`.
pub(super) fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// One step of the way to a value in a RON text (see [`ron_position`]): a struct's field, a
/// list's element, or a map's entry by its string key.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Step<'a> {
    /// The struct field of this name.
    Field(&'a str),
    /// The list element of this 0-based index.
    Item(usize),
    /// The map entry whose key is this string (`"key": value`).
    Key(&'a str),
}

/// The 1-based line and column in RON `text` of the value reached by `steps` from the top-level
/// struct: where the last field's name (a list element's or map entry's start) is written, as
/// deep as the text can be followed; `None` if not even the first step is found. Brackets,
/// strings and comments are followed, so a field is found where it is, not where its name first
/// appears. For errors that point at a value of a configuration file.
pub fn ron_position(text: &str, steps: &[Step<'_>]) -> Option<(usize, usize)> {
    ron_offset(text, steps).map(|offset| line_column(text, offset))
}

/// Byte offset of what [`ron_position`] finds.
pub(super) fn ron_offset(text: &str, steps: &[Step<'_>]) -> Option<usize> {
    let mut scope = ron_spans::struct_body(text, (0, text.len()))?;
    let mut found = None;
    for (k, step) in steps.iter().enumerate() {
        let (at, value) = match *step {
            Step::Field(key) => match ron_spans::keyed_field(text, scope, key) {
                Some((key_start, value)) => (key_start, value),
                None => break,
            },
            Step::Item(i) => match ron_spans::elements(text, scope).get(i) {
                Some(&value) => (value.0, value),
                None => break,
            },
            Step::Key(key) => {
                let quoted = format!("\"{key}\"");
                let entry = ron_spans::elements(text, scope)
                    .into_iter()
                    .find(|&(a, b)| text[a..b].starts_with(&quoted));
                let Some((a, b)) = entry else { break };
                let rest = &text[a + quoted.len()..b];
                let colon = rest.find(':').map_or(b, |c| a + quoted.len() + c + 1);
                let start = colon + text[colon..b].len() - text[colon..b].trim_start().len();
                (a, (start, b))
            }
        };
        found = Some(at);
        if k + 1 < steps.len() {
            match ron_spans::body(text, value) {
                Some(inside) => scope = inside,
                None => break,
            }
        }
    }
    found
}

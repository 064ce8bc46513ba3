//! Random edits of a text, as a user's slip or a damaged file would make them, for the property
//! tests that feed every loader mutated files and require an error or a result, never a panic
//! (issue #31): `tests/scenario_values.rs` for the scenarios, `xtask/src/loader_fuzz.rs` for
//! xtask's configurations, observations and CSVs.

use proptest::prelude::*;

/// One random edit of a text, as a user's slip or a damaged file would make it.
#[derive(Clone, Debug)]
pub enum Mutation {
    /// Delete `len` characters at `at` (a fraction of the length).
    Delete(f64, usize),
    /// Repeat `len` characters at `at`.
    Duplicate(f64, usize),
    /// Replace the `k`-th number (modulo their count) with one of the awkward values.
    Number(usize, usize),
    /// Swap the characters at `at` and the next.
    Swap(f64),
    /// Cut the text at `at`.
    Truncate(f64),
}

/// Values that break naive checks: negative, zero, not a number, overflowing, huge.
pub const AWKWARD: [&str; 8] = ["-1", "0", "NaN", "1e308", "-0.0", "inf", "1e-320", "99999999999"];

/// A random [`Mutation`].
pub fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (0.0..1.0f64, 1usize..40).prop_map(|(a, n)| Mutation::Delete(a, n)),
        (0.0..1.0f64, 1usize..40).prop_map(|(a, n)| Mutation::Duplicate(a, n)),
        (0usize..10_000, 0usize..AWKWARD.len()).prop_map(|(k, v)| Mutation::Number(k, v)),
        (0.0..1.0f64).prop_map(Mutation::Swap),
        (0.0..1.0f64).prop_map(Mutation::Truncate),
    ]
}

/// Spans (in characters) of the numbers of `text`: a digit run with its sign, point and exponent.
fn numbers(chars: &[char]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let starts = chars[i].is_ascii_digit()
            && (i == 0 || !(chars[i - 1].is_alphanumeric() || chars[i - 1] == '_'));
        if !starts {
            i += 1;
            continue;
        }
        let start = if i > 0 && chars[i - 1] == '-' { i - 1 } else { i };
        let mut j = i;
        while j < chars.len()
            && (chars[j].is_ascii_digit()
                || matches!(chars[j], '.' | 'e' | 'E' | '_')
                || (matches!(chars[j], '-' | '+') && matches!(chars[j - 1], 'e' | 'E')))
        {
            j += 1;
        }
        spans.push((start, j));
        i = j;
    }
    spans
}

/// `text` with the edits applied in turn.
pub fn mutate(text: &str, edits: &[Mutation]) -> String {
    let mut chars: Vec<char> = text.chars().collect();
    for edit in edits {
        let at = |f: f64, n: usize| ((f * n as f64) as usize).min(n);
        let n = chars.len();
        match *edit {
            Mutation::Delete(a, len) => {
                let start = at(a, n);
                chars.drain(start..(start + len).min(n));
            }
            Mutation::Duplicate(a, len) => {
                let start = at(a, n);
                let piece: Vec<char> = chars[start..(start + len).min(n)].to_vec();
                chars.splice(start..start, piece);
            }
            Mutation::Number(k, v) => {
                let spans = numbers(&chars);
                if !spans.is_empty() {
                    let (a, b) = spans[k % spans.len()];
                    chars.splice(a..b, AWKWARD[v].chars());
                }
            }
            Mutation::Swap(a) => {
                let i = at(a, n);
                if i + 1 < n {
                    chars.swap(i, i + 1);
                }
            }
            Mutation::Truncate(a) => chars.truncate(at(a, n)),
        }
    }
    chars.into_iter().collect()
}

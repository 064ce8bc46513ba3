//! A small RON scanner for pointing errors at a value: it follows brackets and skips strings,
//! characters and comments, so that a field is found where it is, not where its name first
//! appears in the text. Spans are byte ranges `start..end` of the scenario text.

/// Calls `visit(offset, byte, depth)` for every byte of `text[start..end]` outside strings,
/// characters and comments; `depth` counts brackets from `start` (an opening bracket is
/// visited at the depth outside it, its closing bracket likewise). Stops when `visit`
/// returns true.
fn walk(text: &str, start: usize, end: usize, mut visit: impl FnMut(usize, u8, usize) -> bool) {
    let bytes = &text.as_bytes()[..end.min(text.len())];
    let mut i = start;
    let mut depth = 0usize;
    while i < bytes.len() {
        let b = bytes[i];
        match b {
            b'"' => {
                i += 1;
                while i < bytes.len() && bytes[i] != b'"' {
                    i += if bytes[i] == b'\\' { 2 } else { 1 };
                }
                i += 1;
                continue;
            }
            b'\'' => {
                // A character literal ('a', '\n', '\u{..}'); RON has no other apostrophe.
                i += 1;
                while i < bytes.len() && bytes[i] != b'\'' {
                    i += if bytes[i] == b'\\' { 2 } else { 1 };
                }
                i += 1;
                continue;
            }
            b'r' if matches!(bytes.get(i + 1), Some(b'"' | b'#'))
                && (i == 0 || !is_ident(bytes[i - 1])) =>
            {
                // A raw string r#"..."#.
                let hashes = bytes[i + 1..].iter().take_while(|&&c| c == b'#').count();
                if bytes.get(i + 1 + hashes) == Some(&b'"') {
                    let close: Vec<u8> =
                        std::iter::once(b'"').chain(std::iter::repeat_n(b'#', hashes)).collect();
                    let body = i + 2 + hashes;
                    i = bytes[body..]
                        .windows(close.len())
                        .position(|w| w == close.as_slice())
                        .map_or(bytes.len(), |k| body + k + close.len());
                    continue;
                }
            }
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            b'/' if bytes.get(i + 1) == Some(&b'*') => {
                // Block comments nest in RON.
                let mut level = 0usize;
                while i < bytes.len() {
                    if bytes[i] == b'/' && bytes.get(i + 1) == Some(&b'*') {
                        level += 1;
                        i += 2;
                    } else if bytes[i] == b'*' && bytes.get(i + 1) == Some(&b'/') {
                        level -= 1;
                        i += 2;
                        if level == 0 {
                            break;
                        }
                    } else {
                        i += 1;
                    }
                }
                continue;
            }
            _ => {}
        }
        let stop = match b {
            b'(' | b'[' | b'{' => {
                let stop = visit(i, b, depth);
                depth += 1;
                stop
            }
            b')' | b']' | b'}' => {
                depth = depth.saturating_sub(1);
                visit(i, b, depth)
            }
            _ => visit(i, b, depth),
        };
        if stop {
            return;
        }
        i += 1;
    }
}

fn is_ident(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_'
}

/// The inside of the first bracketed group at depth 0 of `span` (a struct's fields, a
/// list's elements), without its brackets.
pub(super) fn body(text: &str, span: (usize, usize)) -> Option<(usize, usize)> {
    group(text, span, b"([{")
}

/// The fields of the first struct (parenthesised group) at depth 0 of `span`, skipping
/// anything bracketed otherwise (the `#![enable(...)]` attributes before a file's value).
pub(super) fn struct_body(text: &str, span: (usize, usize)) -> Option<(usize, usize)> {
    group(text, span, b"(")
}

fn group(text: &str, span: (usize, usize), openers: &[u8]) -> Option<(usize, usize)> {
    let mut open = None;
    let mut close = None;
    walk(text, span.0, span.1, |i, b, depth| {
        if depth > 0 {
            return false;
        }
        match (open, b) {
            (None, _) if openers.contains(&b) => {
                open = Some(i);
                false
            }
            (Some(_), b')' | b']' | b'}') => {
                close = Some(i);
                true
            }
            _ => false,
        }
    });
    Some((open? + 1, close?))
}

/// The value of field `key` of the struct whose fields are `span` (see [`body`]), without
/// surrounding blanks.
pub(super) fn field(text: &str, span: (usize, usize), key: &str) -> Option<(usize, usize)> {
    keyed_field(text, span, key).map(|(_, value)| value)
}

/// As [`field`], with the offset where the field's name is written.
pub(super) fn keyed_field(
    text: &str,
    span: (usize, usize),
    key: &str,
) -> Option<(usize, (usize, usize))> {
    let bytes = text.as_bytes();
    let mut key_start = None;
    let mut value_start = None;
    let mut value_end = None;
    walk(text, span.0, span.1, |i, b, depth| {
        if depth != 0 {
            return false;
        }
        if let Some(start) = value_start {
            if i >= start && b == b',' {
                value_end = Some(i);
                return true;
            }
            return false;
        }
        let starts_ident = is_ident(b) && (i == 0 || !is_ident(bytes[i - 1]));
        if starts_ident && text[i..].starts_with(key) {
            let after = i + key.len();
            if bytes.get(after).is_some_and(|&c| is_ident(c)) {
                return false;
            }
            let colon = after + text[after..].len() - text[after..].trim_start().len();
            if bytes.get(colon) == Some(&b':') {
                let rest = &text[colon + 1..];
                key_start = Some(i);
                value_start = Some(colon + 1 + rest.len() - rest.trim_start().len());
            }
        }
        false
    });
    let start = value_start?;
    let end = value_end.unwrap_or(span.1).max(start);
    Some((key_start?, (start, start + text[start..end].trim_end().len())))
}

/// The elements of the list whose inside is `span` (see [`body`]), without surrounding
/// blanks.
pub(super) fn elements(text: &str, span: (usize, usize)) -> Vec<(usize, usize)> {
    let mut cuts = vec![span.0];
    walk(text, span.0, span.1, |i, b, depth| {
        if depth == 0 && b == b',' {
            cuts.push(i + 1);
        }
        false
    });
    cuts.push(span.1 + 1);
    cuts.windows(2)
        .map(|w| {
            let piece = &text[w[0]..w[1] - 1];
            let start = w[0] + piece.len() - piece.trim_start().len();
            (start, start + piece.trim().len())
        })
        .filter(|(a, b)| b > a)
        .collect()
}

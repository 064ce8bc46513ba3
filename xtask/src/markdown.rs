//! Markdown tables for the reports: a header row, the `|---|` separator, then one line per row,
//! each cell written as given between `| ` and ` |`.

/// A Markdown table being built row by row.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Table {
    text: String,
}

/// One table line: `| a | b |`.
fn line<I, S>(cells: I) -> String
where
    I: IntoIterator<Item = S>,
    S: AsRef<str>,
{
    let mut out = String::from("|");
    for cell in cells {
        out.push(' ');
        out.push_str(cell.as_ref());
        out.push_str(" |");
    }
    out.push('\n');
    out
}

impl Table {
    /// A table with these column headers (the separator follows them).
    pub fn new<I, S>(headers: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: AsRef<str>,
    {
        let headers: Vec<S> = headers.into_iter().collect();
        let mut text = line(&headers);
        text.push('|');
        text.push_str(&"---|".repeat(headers.len()));
        text.push('\n');
        Self { text }
    }

    /// Appends a row; it should have one cell per header.
    pub fn row<I, S>(&mut self, cells: I) -> &mut Self
    where
        I: IntoIterator<Item = S>,
        S: AsRef<str>,
    {
        self.text.push_str(&line(cells));
        self
    }

    /// The table as Markdown, every line (the last included) ending in a newline.
    pub fn render(&self) -> String {
        self.text.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_renders_header_separator_and_rows() {
        let mut t = Table::new(["model", "predicted (°)"]);
        t.row(["null", "40.000 ± 1.000"]).row(["cohesion".to_owned(), String::new()]);
        assert_eq!(
            t.render(),
            "| model | predicted (°) |\n|---|---|\n| null | 40.000 ± 1.000 |\n| cohesion |  |\n"
        );
    }

    #[test]
    fn a_table_without_rows_is_its_header() {
        assert_eq!(Table::new(["a", "b", "c"]).render(), "| a | b | c |\n|---|---|---|\n");
    }
}

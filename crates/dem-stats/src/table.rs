//! A tiny reader for numeric comma-separated tables with a header row.
//!
//! The format is the one the project's data files use: the first non-blank line names the
//! columns, every following non-blank line holds one number per column. Cells are trimmed;
//! quoting is not supported (numbers never need it). Lines starting with `#` are comments.
//! Every problem is reported with its line, data row and column.

use crate::error::{CellProblem, Result, StatsError};

/// A numeric table: column names and row-major values.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    columns: Vec<String>,
    rows: Vec<Vec<f64>>,
}

impl Table {
    /// Builds a table from names and rows, checking that every row has one finite value per name.
    pub fn new(columns: Vec<String>, rows: Vec<Vec<f64>>) -> Result<Self> {
        check_header(&columns)?;
        for (index, row) in rows.iter().enumerate() {
            if row.len() != columns.len() {
                return Err(StatsError::DimensionMismatch {
                    what: format!("cells in data row {}", index + 1),
                    expected: columns.len(),
                    found: row.len(),
                });
            }
            for (column, value) in columns.iter().zip(row) {
                if !value.is_finite() {
                    return Err(StatsError::NotFinite {
                        what: format!("data row {}, column {column:?}", index + 1),
                        value: *value,
                    });
                }
            }
        }
        Ok(Self { columns, rows })
    }

    /// Parses comma-separated text with a header row. A UTF-8 byte-order mark at the start (what
    /// Excel's "CSV UTF-8" writes) is skipped.
    pub fn parse_csv(text: &str) -> Result<Self> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(index, line)| (index + 1, line.trim()))
            .filter(|(_, line)| !line.is_empty() && !line.starts_with('#'));
        let Some((_, header)) = lines.next() else {
            return Err(StatsError::Header("the text is empty: no header row".into()));
        };
        let columns: Vec<String> = header.split(',').map(|name| name.trim().to_owned()).collect();
        check_header(&columns)?;
        let mut rows = Vec::new();
        for (row_index, (line_number, line)) in lines.enumerate() {
            let row = row_index + 1;
            let cells: Vec<&str> = line.split(',').map(str::trim).collect();
            if cells.len() > columns.len() {
                return Err(StatsError::ExtraCells {
                    line: line_number,
                    row,
                    expected: columns.len(),
                    found: cells.len(),
                });
            }
            let mut values = Vec::with_capacity(columns.len());
            for (column_index, column) in columns.iter().enumerate() {
                let problem = match cells.get(column_index) {
                    None => Some(CellProblem::Missing),
                    Some(&"") => Some(CellProblem::Empty),
                    Some(cell) => match cell.parse::<f64>() {
                        Ok(value) if value.is_finite() => {
                            values.push(value);
                            None
                        }
                        Ok(_) => Some(CellProblem::NotFinite((*cell).to_owned())),
                        Err(_) => Some(CellProblem::NotANumber((*cell).to_owned())),
                    },
                };
                if let Some(problem) = problem {
                    return Err(StatsError::Cell {
                        line: line_number,
                        row,
                        column_number: column_index + 1,
                        column: column.clone(),
                        problem,
                    });
                }
            }
            rows.push(values);
        }
        Ok(Self { columns, rows })
    }

    /// The column names in order.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// The rows, each with one value per column.
    pub fn rows(&self) -> &[Vec<f64>] {
        &self.rows
    }

    /// Number of data rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether the table has no data rows.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The position of a column, or an error listing the names that exist.
    pub fn column_index(&self, name: &str) -> Result<usize> {
        self.columns.iter().position(|column| column == name).ok_or_else(|| {
            StatsError::UnknownColumn { name: name.to_owned(), available: self.columns.clone() }
        })
    }

    /// The values of one column.
    pub fn column(&self, name: &str) -> Result<Vec<f64>> {
        let index = self.column_index(name)?;
        Ok(self.rows.iter().filter_map(|row| row.get(index).copied()).collect())
    }
}

fn check_header(columns: &[String]) -> Result<()> {
    if columns.is_empty() {
        return Err(StatsError::Header("no columns".into()));
    }
    for (index, name) in columns.iter().enumerate() {
        if name.is_empty() {
            return Err(StatsError::Header(format!("column {} has an empty name", index + 1)));
        }
        if columns[..index].contains(name) {
            return Err(StatsError::Header(format!(
                "column {} repeats the name {name:?}",
                index + 1
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_header_rows_and_skips_blank_and_comment_lines() {
        let table = Table::parse_csv("# comment\na, b ,y\n1,2,3\n\n-1.5, 0 ,4e-1\n").unwrap();
        assert_eq!(table.columns(), ["a", "b", "y"]);
        assert_eq!(table.rows(), [vec![1.0, 2.0, 3.0], vec![-1.5, 0.0, 0.4]]);
    }

    /// Excel's "CSV UTF-8" starts with a byte-order mark, which once became part of the first
    /// column's name (`unknown column "a"; the table has columns ["\u{feff}a", …]`).
    #[test]
    fn a_byte_order_mark_is_not_part_of_the_first_column() {
        let table = Table::parse_csv("\u{feff}a,b,y\n1,2,3\n").unwrap();
        assert_eq!(table.columns(), ["a", "b", "y"]);
        assert_eq!(table.column_index("a").unwrap(), 0);
    }

    #[test]
    fn names_line_row_and_column_of_a_bad_cell() {
        let err = Table::parse_csv("a,b,y\n1,2,3\n1,x,3\n").unwrap_err();
        assert_eq!(
            err,
            StatsError::Cell {
                line: 3,
                row: 2,
                column_number: 2,
                column: "b".into(),
                problem: CellProblem::NotANumber("x".into()),
            }
        );
        assert!(err.to_string().contains("line 3 (data row 2), column 2 (\"b\")"));
    }

    #[test]
    fn reports_missing_empty_and_non_finite_cells() {
        let missing = Table::parse_csv("a,b,y\n1,2\n").unwrap_err();
        assert!(matches!(
            missing,
            StatsError::Cell { column_number: 3, problem: CellProblem::Missing, .. }
        ));
        let empty = Table::parse_csv("a,b,y\n1,,2\n").unwrap_err();
        assert!(matches!(
            empty,
            StatsError::Cell { column_number: 2, problem: CellProblem::Empty, .. }
        ));
        let nan = Table::parse_csv("a,b,y\n1,NaN,2\n").unwrap_err();
        assert!(matches!(nan, StatsError::Cell { problem: CellProblem::NotFinite(_), .. }));
        let extra = Table::parse_csv("a,b\n1,2,3\n").unwrap_err();
        assert!(matches!(extra, StatsError::ExtraCells { line: 2, found: 3, .. }));
    }

    #[test]
    fn rejects_bad_headers_and_unknown_columns() {
        assert!(matches!(Table::parse_csv(""), Err(StatsError::Header(_))));
        assert!(matches!(Table::parse_csv("a,a\n1,2"), Err(StatsError::Header(_))));
        assert!(matches!(Table::parse_csv("a,,b\n1,2,3"), Err(StatsError::Header(_))));
        let table = Table::parse_csv("a,y\n1,2\n").unwrap();
        assert!(matches!(table.column("z"), Err(StatsError::UnknownColumn { .. })));
    }
}

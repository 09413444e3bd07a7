//! A CSV file read back as text fields, for tests that check what was written.

use std::path::Path;

/// A CSV's header and rows, every field as written.
pub struct Table {
    /// Column names.
    pub header: Vec<String>,
    /// Rows of fields.
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// Parses CSV `bytes`.
    pub fn parse(bytes: &[u8]) -> Table {
        let mut reader = csv::Reader::from_reader(bytes);
        let header = reader.headers().expect("header").iter().map(String::from).collect();
        let rows = reader.records().map(|r| r.expect("row").iter().map(String::from).collect()).collect();
        Table { header, rows }
    }

    /// Reads the CSV at `path`.
    pub fn read(path: &Path) -> Table {
        Table::parse(&std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
    }

    /// The index of column `name`.
    pub fn column(&self, name: &str) -> usize {
        self.header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"))
    }

    /// Every field of the given columns parses as a finite number.
    pub fn assert_finite(&self, columns: impl Iterator<Item = usize>, what: &str) -> Result<(), String> {
        for column in columns {
            for (r, row) in self.rows.iter().enumerate() {
                let value: f64 =
                    row[column].parse().map_err(|_| format!("{what} row {r}: `{}` is not a number", row[column]))?;
                if !value.is_finite() {
                    return Err(format!("{what} row {r} column {}: {value}", self.header[column]));
                }
            }
        }
        Ok(())
    }

    /// Field `column` of `row` as a number.
    pub fn number(&self, row: usize, column: usize) -> f64 {
        self.rows[row][column].parse().unwrap_or_else(|_| panic!("row {row} column {column}: not a number"))
    }

    /// Column `name` as numbers.
    pub fn numbers(&self, name: &str) -> Vec<f64> {
        let column = self.column(name);
        (0..self.rows.len()).map(|r| self.number(r, column)).collect()
    }

    /// The rows with column `name` left out.
    pub fn without(&self, name: &str) -> Vec<Vec<String>> {
        let column = self.column(name);
        self.rows
            .iter()
            .map(|r| r.iter().enumerate().filter(|(c, _)| *c != column).map(|(_, f)| f.clone()).collect())
            .collect()
    }
}

//! The vocabulary of the table of figures: cells and rows, shared by the table (`table`) and
//! the sections that add rows to it (`downhand`), and laid out by `markdown` and `html`.

/// One cell: its text and whether it reports a problem (a limit exceeded, a failed solve).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Cell {
    /// What the cell shows.
    pub text: String,
    /// Whether it reports a problem (drawn highlighted).
    pub bad: bool,
}

/// A row of the table.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Row {
    /// A heading row grouping the figures below it.
    Section(&'static str),
    /// One figure for every controller. `timing` marks wall-clock figures, which differ from
    /// run to run.
    Figure { label: String, cells: Vec<Cell>, timing: bool },
}

/// The text shown where a figure does not apply.
pub(super) const NOT_APPLICABLE: &str = "–";

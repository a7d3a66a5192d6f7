//! preyswarm's reports: what an analysis hands over, and how it becomes files.
//!
//! An analysis returns [`Section`]s of paragraphs, [`Table`]s and [`Figure`]s, each with a
//! caption saying what it shows and how it was computed; a [`Report`] is an ordered list of
//! them with a manifest. This crate turns them into the bytes of a report directory
//! (`index.html`, `report.md`, `figures/*.svg|png`, `tables/*.csv`, `manifest.json`,
//! see [`Report::files`]); it computes no science and does no I/O of its own, so whoever
//! writes the files decides how (preyswarm writes each one atomically).
//!
//! ```
//! use preyswarm_report::{Report, Section, Table};
//! let mut t = Table::new("counts", "Robots per state.", &["state", "robots"], true);
//! t.push(vec!["rest".into(), "3".into()]);
//! let report = Report {
//!     title: "A report".into(),
//!     intro: vec!["One table, **no** figure.".into()],
//!     sections: vec![Section { id: "s".into(), title: "S".into(), paragraphs: vec![], tables: vec![t], figures: vec![] }],
//!     manifest: serde_json::json!({ "seed": 1 }),
//! };
//! let files = report.files();
//! let csv = files.iter().find(|f| f.path == "tables/counts.csv").unwrap();
//! assert_eq!(csv.bytes, b"state,robots\nrest,3\n");
//! assert_eq!(files.last().unwrap().path, "manifest.json");
//! ```

#![warn(missing_docs)]

pub mod figures;
mod write;

pub use figures::{Item, PALETTE, Plot, Rendered, dashed, line, steps};
pub use write::{OutFile, plain};

/// A table: a CSV file and, when small, a table in the report.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// File stem (`e2_performance` → `tables/e2_performance.csv`).
    pub name: String,
    /// What the table shows and how it was computed.
    pub caption: String,
    /// Column names.
    pub header: Vec<String>,
    /// Rows of cells.
    pub rows: Vec<Vec<String>>,
    /// Whether the report shows it in full (otherwise it links to the CSV).
    pub inline: bool,
}

impl Table {
    /// An empty table with these columns; `inline`: shown in full in the report.
    pub fn new(name: &str, caption: &str, header: &[&str], inline: bool) -> Table {
        Table {
            name: name.into(),
            caption: caption.into(),
            header: header.iter().map(|s| s.to_string()).collect(),
            rows: Vec::new(),
            inline,
        }
    }

    /// Appends a row.
    pub fn push(&mut self, row: Vec<String>) {
        self.rows.push(row);
    }

    /// The cell of row `row` in the column named `column`, if both exist.
    pub fn cell(&self, row: usize, column: &str) -> Option<&str> {
        let k = self.header.iter().position(|h| h == column)?;
        self.rows.get(row)?.get(k).map(String::as_str)
    }

    /// The table as CSV.
    pub fn csv(&self) -> String {
        // The csv crate quotes what needs it (commas, quotes, line ends) and nothing else.
        let mut w =
            csv::WriterBuilder::new().flexible(true).terminator(csv::Terminator::Any(b'\n')).from_writer(Vec::new());
        let rows = std::iter::once(&self.header).chain(&self.rows);
        for r in rows {
            w.write_record(r).expect("writing to memory cannot fail");
        }
        let bytes = w.into_inner().expect("writing to memory cannot fail");
        String::from_utf8(bytes).expect("the cells are text")
    }
}

/// A figure of one or more panels.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// File stem.
    pub name: String,
    /// What it shows and how it was computed.
    pub caption: String,
    /// Its panels.
    pub panels: Vec<Plot>,
    /// Panels per row.
    pub columns: usize,
}

/// One part of the report.
#[derive(Clone, Debug, PartialEq)]
pub struct Section {
    /// Anchor.
    pub id: String,
    /// Heading.
    pub title: String,
    /// Paragraphs of text, with `**bold**`, `*emphasis*` and `` `code` `` markup.
    pub paragraphs: Vec<String>,
    /// Tables.
    pub tables: Vec<Table>,
    /// Figures.
    pub figures: Vec<Figure>,
}

/// A whole report.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// Title.
    pub title: String,
    /// Opening paragraphs.
    pub intro: Vec<String>,
    /// The sections, in order.
    pub sections: Vec<Section>,
    /// The manifest (version, seed, configurations).
    pub manifest: serde_json::Value,
}

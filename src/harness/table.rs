//! Markdown tables of the study reports as data: a header, the alignment of
//! each column and rows of cells, rendered in one place (`render`), so a
//! report builds its tables from rows instead of long sequences of formatted
//! lines. Presentation only: no number is computed here.

/// The alignment of a column, written in the separator line under the header.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Align {
    /// No alignment marker: `---`.
    #[default]
    None,
    /// Left: `:--`.
    Left,
    /// Right: `--:`.
    Right,
    /// Centre: `:-:`.
    Center,
}

impl Align {
    fn separator(self) -> &'static str {
        match self {
            Align::None => "---",
            Align::Left => ":--",
            Align::Right => "--:",
            Align::Center => ":-:",
        }
    }
}

/// A markdown table: header cells, one alignment per column, rows of cells.
#[derive(Clone, Debug, Default)]
pub struct Table {
    header: Vec<String>,
    align: Vec<Align>,
    rows: Vec<Vec<String>>,
}

impl Table {
    /// A table with these header cells, every column without alignment marker.
    pub fn new<S: AsRef<str>>(header: &[S]) -> Table {
        Table {
            header: header.iter().map(|h| h.as_ref().to_string()).collect(),
            align: vec![Align::None; header.len()],
            rows: Vec::new(),
        }
    }

    /// Sets the alignment of every column (one entry per header cell).
    ///
    /// # Errors
    /// When the number of alignments differs from the number of header cells.
    pub fn with_align(mut self, align: &[Align]) -> Result<Table, String> {
        if align.len() != self.header.len() {
            return Err(format!(
                "table align: {} alignments for {} columns (must be equal)",
                align.len(),
                self.header.len()
            ));
        }
        self.align = align.to_vec();
        Ok(self)
    }

    /// Appends a row of cells. A row may have fewer or more cells than the
    /// header (markdown allows it; the reports keep their historical rows).
    pub fn row<I, S>(&mut self, cells: I)
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        self.rows.push(cells.into_iter().map(Into::into).collect());
    }

    /// The number of rows (header and separator aside).
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether the table has no row.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The table as markdown: `| a | b |` lines, the separator under the
    /// header, one line per row, each line ending in a newline.
    pub fn render(&self) -> String {
        let mut s = String::new();
        line(&mut s, self.header.iter().map(String::as_str));
        s.push('|');
        for a in &self.align {
            s.push_str(a.separator());
            s.push('|');
        }
        s.push('\n');
        for r in &self.rows {
            line(&mut s, r.iter().map(String::as_str));
        }
        s
    }
}

/// One table line of cells: `| c1 | c2 |`.
fn line<'a>(s: &mut String, cells: impl Iterator<Item = &'a str>) {
    s.push('|');
    for c in cells {
        s.push(' ');
        s.push_str(c);
        s.push_str(" |");
    }
    s.push('\n');
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_header_separator_and_rows() {
        let mut t = Table::new(&["scheme", "N"]);
        t.row(["base", "50"]);
        t.row(vec!["cubic".to_string(), "100".to_string()]);
        assert_eq!(
            t.render(),
            "| scheme | N |\n|---|---|\n| base | 50 |\n| cubic | 100 |\n"
        );
        assert_eq!(t.len(), 2);
    }

    #[test]
    fn alignment_markers_and_length_check() {
        let t = Table::new(&["a", "b", "c", "d"])
            .with_align(&[Align::None, Align::Left, Align::Right, Align::Center])
            .unwrap();
        assert_eq!(t.render(), "| a | b | c | d |\n|---|:--|--:|:-:|\n");
        let e = Table::new(&["a", "b"])
            .with_align(&[Align::Left])
            .unwrap_err();
        assert!(e.contains("1 alignments for 2 columns"), "{e}");
    }

    #[test]
    fn empty_table_and_ragged_rows() {
        let mut t = Table::new(&["x"]);
        assert!(t.is_empty());
        t.row(["1", "2"]);
        t.row(["---"]);
        assert_eq!(t.render(), "| x |\n|---|\n| 1 | 2 |\n| --- |\n");
    }
}

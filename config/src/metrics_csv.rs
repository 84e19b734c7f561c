//! `metrics.csv` files of run directories (skill-trainer and learner): one header, one row per evaluation or iteration, flushed as it goes so a crash keeps what was measured.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

/// A CSV file with fixed columns.
pub struct MetricsCsv {
    out: BufWriter<File>,
    columns: usize,
}

impl MetricsCsv {
    /// Creates (truncating) `path` and writes the header.
    pub fn create(path: &Path, columns: &[&str]) -> std::io::Result<Self> {
        let mut out = BufWriter::new(File::create(path)?);
        writeln!(out, "{}", columns.join(","))?;
        out.flush()?;
        Ok(MetricsCsv { out, columns: columns.len() })
    }

    /// Appends one row; the values must match the header.
    pub fn row(&mut self, values: &[f64]) -> std::io::Result<()> {
        assert_eq!(values.len(), self.columns, "a metrics row must match the header");
        writeln!(self.out, "{}", cells(values).join(","))?;
        self.out.flush()
    }

    /// Appends one row whose first column is text (a phase name, say).
    pub fn labeled_row(&mut self, label: &str, values: &[f64]) -> std::io::Result<()> {
        assert_eq!(values.len() + 1, self.columns, "a metrics row must match the header");
        writeln!(self.out, "{label},{}", cells(values).join(","))?;
        self.out.flush()
    }
}

fn cells(values: &[f64]) -> Vec<String> {
    values.iter().map(|v| if v.fract() == 0.0 && v.abs() < 1e15 { format!("{v}") } else { format!("{v:.6e}") }).collect()
}

impl MetricsCsv {
    /// Opens `path` for appending rows under its existing header (a resumed run).
    pub fn append(path: &Path, columns: &[&str]) -> std::io::Result<Self> {
        let out = BufWriter::new(std::fs::OpenOptions::new().append(true).open(path)?);
        Ok(MetricsCsv { out, columns: columns.len() })
    }
}

/// A metrics file that cannot be read, parsed or rewritten; the message names the file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct CsvError(pub String);

/// Keeps the header of `path` and the rows `keep` accepts (given the row's cells), dropping the
/// rest: what a resumed run redoes. The file is replaced atomically.
pub fn keep_rows(path: &Path, keep: impl Fn(&[&str]) -> bool) -> Result<(), CsvError> {
    let text = std::fs::read_to_string(path).map_err(|e| CsvError(format!("cannot read {}: {e}", path.display())))?;
    let mut lines = text.lines();
    let mut kept = String::from(lines.next().unwrap_or_default());
    kept.push('\n');
    for line in lines.filter(|l| keep(&l.split(',').collect::<Vec<_>>())) {
        kept.push_str(line);
        kept.push('\n');
    }
    sisl_core::atomic_file::write_atomic(path, kept.as_bytes()).map_err(|e| CsvError(format!("cannot rewrite {}: {e}", path.display())))
}

/// A metrics file whose first column is a label (the learner's `phase`), parsed back.
#[derive(Debug, Clone, PartialEq)]
pub struct LabeledRows {
    /// The names of the numeric columns (the label's is not among them).
    pub header: Vec<String>,
    /// Per row its label and values; a cell that is not a number (a NaN written as `NaN` parses)
    /// reads as NaN.
    pub rows: Vec<(String, Vec<f64>)>,
}

impl LabeledRows {
    /// The position of column `name` among the values.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// The values of the rows labelled `label`, in file order.
    pub fn labelled<'a>(&'a self, label: &'a str) -> impl Iterator<Item = &'a [f64]> + 'a {
        self.rows.iter().filter(move |(l, _)| l == label).map(|(_, v)| v.as_slice())
    }

    /// Column `name` of the rows labelled `label` (NaN where the row is short or the column absent).
    pub fn series(&self, label: &str, name: &str) -> Vec<f64> {
        let c = self.column(name);
        self.labelled(label).map(|v| c.and_then(|c| v.get(c)).copied().unwrap_or(f64::NAN)).collect()
    }
}

/// Parses a labelled metrics file (first column a label) back.
pub fn read_labeled(path: &Path) -> Result<LabeledRows, CsvError> {
    let text = std::fs::read_to_string(path).map_err(|e| CsvError(format!("cannot read {}: {e}", path.display())))?;
    let mut lines = text.lines();
    let header =
        lines.next().ok_or_else(|| CsvError(format!("{} is empty", path.display())))?.split(',').skip(1).map(String::from).collect();
    let rows = lines
        .filter_map(|l| l.split_once(','))
        .map(|(label, rest)| (label.to_string(), rest.split(',').map(|c| c.parse::<f64>().unwrap_or(f64::NAN)).collect()))
        .collect();
    Ok(LabeledRows { header, rows })
}

/// Parses a metrics file back: the header and the rows.
pub fn read(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().ok_or(format!("{} is empty", path.display()))?.split(',').map(String::from).collect();
    let rows = lines
        .enumerate()
        .map(|(i, l)| {
            l.split(',')
                .map(|c| c.parse::<f64>().map_err(|_| format!("{} line {}: '{c}' is not a number", path.display(), i + 2)))
                .collect()
        })
        .collect::<Result<Vec<Vec<f64>>, String>>()?;
    Ok((header, rows))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_labelled_file_reads_back_by_label_and_column_name() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.csv");
        let mut csv = MetricsCsv::create(&path, &["phase", "iteration", "return"]).unwrap();
        csv.labeled_row("train", &[1.0, 0.5]).unwrap();
        csv.labeled_row("test", &[1.0, f64::NAN]).unwrap();
        csv.labeled_row("train", &[2.0, 0.25]).unwrap();
        drop(csv);
        let m = read_labeled(&path).unwrap();
        assert_eq!(m.header, ["iteration", "return"]);
        assert_eq!(m.series("train", "return"), [0.5, 0.25]);
        assert!(m.series("test", "return")[0].is_nan());
        assert!(m.series("train", "absent").iter().all(|v| v.is_nan()));
        assert!(read_labeled(&dir.path().join("none.csv")).unwrap_err().0.contains("cannot read"));
    }
}

//! The report: one section per experiment in `DIR/README.md`, every table in markdown with the
//! CSV and figures beside it.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::error::{ExperimentError, Result};
use crate::runner::RunResult;

/// What one experiment contributed to the report.
#[derive(Clone, Debug, Default)]
pub struct Section {
    /// Experiment name (its folder below the output root).
    pub name: String,
    pub title: String,
    pub description: String,
    /// Markdown body: tables, the ordering verdicts, notes on what is not built.
    pub markdown: String,
    /// Every table and figure file written, relative to the output root.
    pub files: Vec<PathBuf>,
}

impl Section {
    /// The section of experiment `e` with its body and files.
    pub fn new(e: &crate::spec::ExperimentSpec, markdown: String, files: Vec<PathBuf>) -> Self {
        Self { name: e.name.clone(), title: e.title.clone(), description: e.description.clone(), markdown, files }
    }
}

/// Write a CSV file atomically from a header and rows.
pub fn write_csv(path: &Path, header: &[&str], rows: &[Vec<String>]) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).map_err(|e| ExperimentError::Plot { path: path.into(), why: e.to_string() })?;
    for r in rows {
        w.write_record(r).map_err(|e| ExperimentError::Plot { path: path.into(), why: e.to_string() })?;
    }
    let bytes = w.into_inner().map_err(|e| ExperimentError::Plot { path: path.into(), why: e.to_string() })?;
    weave_sim::output::write_atomic(path, &bytes).map_err(|e| ExperimentError::io(path, e))
}

/// Read a CSV file into its header and rows of strings.
pub fn read_csv(path: &Path) -> Result<(Vec<String>, Vec<Vec<String>>)> {
    let mut r =
        csv::Reader::from_path(path).map_err(|e| ExperimentError::Parse { path: path.into(), why: e.to_string() })?;
    let header = r
        .headers()
        .map_err(|e| ExperimentError::Parse { path: path.into(), why: e.to_string() })?
        .iter()
        .map(String::from)
        .collect();
    let mut rows = Vec::new();
    for rec in r.records() {
        let rec = rec.map_err(|e| ExperimentError::Parse { path: path.into(), why: e.to_string() })?;
        rows.push(rec.iter().map(String::from).collect());
    }
    Ok((header, rows))
}

/// Column `name` of a CSV read by [`read_csv`] as numbers (NaN where empty or not a number).
pub fn column(header: &[String], rows: &[Vec<String>], name: &str) -> Vec<f64> {
    let Some(j) = header.iter().position(|h| h == name) else { return vec![f64::NAN; rows.len()] };
    rows.iter().map(|r| r.get(j).and_then(|v| v.parse().ok()).unwrap_or(f64::NAN)).collect()
}

/// Column `name` as strings.
pub fn text_column(header: &[String], rows: &[Vec<String>], name: &str) -> Vec<String> {
    let Some(j) = header.iter().position(|h| h == name) else { return vec![String::new(); rows.len()] };
    rows.iter().map(|r| r.get(j).cloned().unwrap_or_default()).collect()
}

/// A number for a CSV cell: full precision, empty for NaN.
pub fn cell(x: f64) -> String {
    if x.is_finite() {
        format!("{x}")
    } else {
        String::new()
    }
}

/// Values for the report's prose, "5000, 5500, 6000" (not the `[5000.0, 5500.0, 6000.0]` of
/// `Debug`).
pub fn listed<T: std::fmt::Display>(values: &[T]) -> String {
    values.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(", ")
}

/// What a figure's title adds when some of its runs are stale ([`crate::runner::RunResult::stale`]).
pub const STALE_MARK: &str = " [stale runs]";

/// [`STALE_MARK`] when any of `results` is stale, else nothing.
pub fn stale_mark(results: &[RunResult]) -> &'static str {
    if results.iter().any(|r| r.stale) {
        STALE_MARK
    } else {
        ""
    }
}

/// The warning at the head of a section drawn from `results` when some of them are stale: how
/// many, and the command that makes them again with this build.
pub fn stale_note(results: &[RunResult], experiment: &str) -> Option<String> {
    let mut keys: Vec<String> = results.iter().filter(|r| r.stale).map(|r| r.spec.key()).collect();
    keys.sort();
    keys.dedup();
    let mut all: Vec<String> = results.iter().map(|r| r.spec.key()).collect();
    all.sort();
    all.dedup();
    (!keys.is_empty()).then(|| {
        format!(
            "> **Stale:** {} of the {} runs of this section are not known to be this build's: \
             each has no recorded fingerprint, or one that differs from this build's (another \
             simulator or controller behaviour, other settings, predictor or policy). Its tables \
             and figures are those runs' numbers; `weave reproduce --only {experiment}` makes \
             them again.\n\n",
            keys.len(),
            all.len()
        )
    })
}

/// `DIR/README.md` from the sections.
pub fn write_readme(root: &Path, heading: &str, preamble: &str, sections: &[Section]) -> Result<PathBuf> {
    let mut md = format!("# {heading}\n\n{preamble}\n");
    for s in sections {
        let _ = write!(md, "\n## {}\n\n", s.title);
        if !s.description.is_empty() {
            let _ = writeln!(md, "{}\n", s.description.trim());
        }
        md.push_str(s.markdown.trim_end());
        md.push_str("\n\n");
        let mut figures = s.files.iter().filter(|f| f.extension().is_some_and(|x| x == "png")).peekable();
        if figures.peek().is_some() {
            for f in figures {
                let _ = writeln!(md, "![{}]({})\n", f.file_stem().and_then(|x| x.to_str()).unwrap_or(""), f.display());
            }
        }
        let list: Vec<String> = s.files.iter().map(|f| format!("`{}`", f.display())).collect();
        if !list.is_empty() {
            let _ = writeln!(md, "Files: {}\n", list.join(", "));
        }
    }
    let path = root.join("README.md");
    weave_sim::output::write_atomic(&path, md.as_bytes()).map_err(|e| ExperimentError::io(&path, e))?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::listed;

    #[test]
    fn listed_values_read_as_prose() {
        assert_eq!(listed(&[5000.0, 5500.0, 6500.5]), "5000, 5500, 6500.5");
        assert_eq!(listed(&[1u64, 2, 3]), "1, 2, 3");
        assert_eq!(listed::<u64>(&[]), "");
    }
}

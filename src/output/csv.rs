//! Probe time series as CSV: a header `t,<name1>,<name2>,...` and one row per sample, in SI
//! units, flushed to the operating system after every row.

use super::OutputError;
use crate::math::Real;
use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// Appends probe samples to a CSV file.
///
/// Each row is handed to the operating system in one write as soon as it is complete, so a crash
/// of the program loses at most the row being written. Values are written with ten significant
/// digits (`1.234567890e3`); NaN (a dry probe) is written as `nan` and infinities as `inf` and
/// `-inf`, which [`parse_value`], Python and most CSV readers accept.
#[derive(Debug)]
pub struct ProbeWriter {
    file: File,
    path: PathBuf,
    columns: usize,
    line: String,
}

impl ProbeWriter {
    /// Creates (or truncates) the file at `path` and writes the header: `t` then `columns`.
    ///
    /// Column names must not be empty nor contain a comma, quote or line break; an
    /// [`io::ErrorKind::InvalidInput`] error is returned otherwise.
    pub fn create(path: impl AsRef<Path>, columns: &[&str]) -> Result<Self, OutputError> {
        let path = path.as_ref().to_path_buf();
        if let Some(bad) = columns
            .iter()
            .find(|c| c.is_empty() || c.contains([',', '"', '\n', '\r']))
        {
            return Err(OutputError::new(
                &path,
                "write",
                io::Error::new(
                    io::ErrorKind::InvalidInput,
                    format!("invalid CSV column name {bad:?}"),
                ),
            ));
        }
        let mut file = File::create(&path).map_err(|e| OutputError::new(&path, "create", e))?;
        let mut header = String::from("t");
        for c in columns {
            header.push(',');
            header.push_str(c);
        }
        header.push('\n');
        file.write_all(header.as_bytes())
            .map_err(|e| OutputError::new(&path, "write", e))?;
        Ok(Self {
            file,
            path,
            columns: columns.len(),
            line: String::new(),
        })
    }

    /// The file written to.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Number of probe columns after the time column.
    pub fn columns(&self) -> usize {
        self.columns
    }

    /// Appends one row: time `t` (s) and one value per column. A row of the wrong length is
    /// rejected with an [`io::ErrorKind::InvalidInput`] error and nothing is written.
    pub fn write_row(&mut self, t: Real, values: &[Real]) -> Result<(), OutputError> {
        if values.len() != self.columns {
            return Err(OutputError::new(
                &self.path,
                "write",
                io::Error::new(
                    io::ErrorKind::InvalidInput,
                    format!(
                        "a row of {} values for {} columns",
                        values.len(),
                        self.columns
                    ),
                ),
            ));
        }
        self.line.clear();
        push_value(&mut self.line, t);
        for &v in values {
            self.line.push(',');
            push_value(&mut self.line, v);
        }
        self.line.push('\n');
        self.file
            .write_all(self.line.as_bytes())
            .map_err(|e| OutputError::new(&self.path, "write", e))
    }

    /// Syncs the rows written so far to the disk (they are already with the operating system
    /// after each [`write_row`](Self::write_row); this also survives a power loss).
    pub fn sync(&self) -> Result<(), OutputError> {
        self.file
            .sync_data()
            .map_err(|e| OutputError::new(&self.path, "sync", e))
    }
}

/// Formats one value as [`ProbeWriter`] writes it.
pub fn format_value(v: Real) -> String {
    let mut s = String::new();
    push_value(&mut s, v);
    s
}

/// Parses one value as [`ProbeWriter`] writes it (`nan`, `inf`, `-inf` or a decimal number).
pub fn parse_value(s: &str) -> Option<Real> {
    s.trim().parse().ok()
}

fn push_value(out: &mut String, v: Real) {
    use std::fmt::Write as _;
    if v.is_nan() {
        out.push_str("nan");
    } else if v.is_infinite() {
        out.push_str(if v > 0.0 { "inf" } else { "-inf" });
    } else {
        // Writing into a String cannot fail.
        let _ = write!(out, "{v:.9e}");
    }
}

//! Reads back the experiment's own CSV files (trajectories, identification trace) by
//! column name, so figures can be drawn from an output directory after the run.

use std::path::{Path, PathBuf};

use super::FigureError;

/// A CSV file held as text fields, parsed to numbers per column on request.
#[derive(Debug, Clone)]
pub struct CsvTable {
    path: PathBuf,
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl CsvTable {
    /// Reads `path` (comma-separated, one header line, no quoting: what this crate writes).
    pub fn read(path: &Path) -> Result<Self, FigureError> {
        let text = std::fs::read_to_string(path).map_err(|source| FigureError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut lines = text.lines();
        let header: Vec<String> = lines
            .next()
            .ok_or_else(|| FigureError::data(path, "the file is empty (no header line)"))?
            .split(',')
            .map(|s| s.trim().to_string())
            .collect();
        let mut rows = Vec::new();
        for (i, line) in lines.enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let fields: Vec<String> = line.split(',').map(|s| s.trim().to_string()).collect();
            if fields.len() != header.len() {
                return Err(FigureError::data(
                    path,
                    format!(
                        "line {}: {} fields, the header has {}",
                        i + 2,
                        fields.len(),
                        header.len()
                    ),
                ));
            }
            rows.push(fields);
        }
        Ok(Self {
            path: path.to_path_buf(),
            header,
            rows,
        })
    }

    /// Data rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// True without data rows.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Column names in file order.
    pub fn header(&self) -> &[String] {
        &self.header
    }

    /// The numbers of column `name`; an empty field is NaN (a missing measurement).
    pub fn column(&self, name: &str) -> Result<Vec<f64>, FigureError> {
        let j = self
            .header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| FigureError::data(&self.path, format!("no column `{name}`")))?;
        self.rows
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let f = &r[j];
                if f.is_empty() {
                    return Ok(f64::NAN);
                }
                f.parse::<f64>().map_err(|_| {
                    FigureError::data(
                        &self.path,
                        format!("line {}, column `{name}`: `{f}` is not a number", i + 2),
                    )
                })
            })
            .collect()
    }

    /// Column `name` if the file has it (older files lack some columns).
    pub fn column_if_present(&self, name: &str) -> Result<Option<Vec<f64>>, FigureError> {
        if self.header.iter().any(|h| h == name) {
            self.column(name).map(Some)
        } else {
            Ok(None)
        }
    }

    /// Every column whose name starts with `prefix`, as (rest of the name, numbers).
    pub fn columns_with_prefix(
        &self,
        prefix: &str,
    ) -> Result<Vec<(String, Vec<f64>)>, FigureError> {
        self.header
            .iter()
            .filter_map(|h| h.strip_prefix(prefix).map(|rest| (h, rest)))
            .map(|(h, rest)| Ok((rest.to_string(), self.column(h)?)))
            .collect()
    }
}

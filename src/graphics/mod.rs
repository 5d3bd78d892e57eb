//! Figures of an experiment's output directory (docs/design.md §10; the paper's Fig. 2 and
//! Fig. 3), drawn from the files the runner wrote, so they can be redrawn after a run and
//! after `--jobs` workers have merged their results.
//!
//! plotters draws each figure as SVG; resvg rasterises it to PNG with a sans-serif system
//! font (Debian: `fonts-dejavu-core`). Both files are written.

mod control;
mod estimation;
mod plot;
mod render;
mod table;

use std::path::{Path, PathBuf};

pub use control::control_svg;
pub use estimation::estimation_svg;
pub use render::{svg_to_png, FONT_DIR_ENV};
pub use table::CsvTable;

use crate::experiment::{Summary, IDENTIFICATION_CSV};
use crate::identification::IdentificationReport;

/// File stem of the estimation figure (`.png` and `.svg`).
pub const ESTIMATION_FIGURE: &str = "estimation";
/// File stem of the control figure (`.png` and `.svg`).
pub const CONTROL_FIGURE: &str = "control";

/// Why a figure could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A data file does not hold what the figure needs.
    #[error("{}: {message}", path.display())]
    Data {
        /// The file.
        path: PathBuf,
        /// What is wrong (line, column, value).
        message: String,
    },
    /// Drawing or rasterising failed.
    #[error("drawing {}: {message}", path.display())]
    Draw {
        /// The figure.
        path: PathBuf,
        /// What failed.
        message: String,
    },
    /// No font for the text.
    #[error("{0}")]
    NoFont(String),
}

impl FigureError {
    fn data(path: &Path, message: impl Into<String>) -> Self {
        Self::Data {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }

    fn draw(path: &Path, message: impl Into<String>) -> Self {
        Self::Draw {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}

/// Writes `stem.svg` and `stem.png` into `dir`; returns the PNG's path.
fn write_figure(dir: &Path, stem: &str, svg: &str) -> Result<PathBuf, FigureError> {
    let svg_path = dir.join(format!("{stem}.svg"));
    std::fs::write(&svg_path, svg).map_err(|source| FigureError::Io {
        path: svg_path,
        source,
    })?;
    let png = dir.join(format!("{stem}.png"));
    svg_to_png(svg, &png)?;
    Ok(png)
}

/// Draws the figures of the run in `out_dir` described by `summary`: `estimation.png`
/// when an identification phase left `identification.csv` and its report, and
/// `control.png` from the CSVs of the controllers that finished, in run order. Returns
/// the PNGs written.
pub fn write_figures(out_dir: &Path, summary: &Summary) -> Result<Vec<PathBuf>, FigureError> {
    let mut written = Vec::new();
    let trace_path = out_dir.join(IDENTIFICATION_CSV);
    if let (Some(report), true) = (&summary.identification, trace_path.exists()) {
        let report: IdentificationReport = serde_json::from_value(report.clone()).map_err(|e| {
            FigureError::data(
                &out_dir.join(crate::experiment::SUMMARY_FILE),
                format!("`identification`: {e}"),
            )
        })?;
        let trace = CsvTable::read(&trace_path)?;
        let svg = estimation_svg(&trace, &report, summary.scenario.dt_s)?;
        written.push(write_figure(out_dir, ESTIMATION_FIGURE, &svg)?);
    }
    let mut runs = Vec::new();
    for name in &summary.run_order {
        if let Some(c) = summary.controllers.get(name) {
            runs.push((name.clone(), CsvTable::read(&out_dir.join(&c.csv))?));
        }
    }
    if !runs.is_empty() {
        let svg = control_svg(&runs, summary.scenario.control_start_t_s)?;
        written.push(write_figure(out_dir, CONTROL_FIGURE, &svg)?);
    }
    Ok(written)
}

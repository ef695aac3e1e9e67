//! PNG figures of a replay, drawn like the paper's: the contact force against time for every
//! law with the force error beneath (Fig. 7), the path on the workpiece with the error along
//! the contour beneath (Fig. 8), the contact force while the tool passes one feature
//! (Fig. 9–13), a regression's force over its baseline, and the panels of a sweep's report.
//!
//! Figures are drawn with plotters into an RGB buffer and encoded with `png`; text uses DejaVu
//! Sans embedded in the binary (`assets/fonts/`, with its licence), so a machine without
//! system fonts or fontconfig draws the same pixels. Every file is written to a hidden
//! temporary file in the same folder and renamed onto its name, so a figure is either whole
//! or absent.

mod baseline_figure;
mod canvas;
mod feature_figure;
mod force_figure;
mod panels;
mod path_figure;

use std::fs;
use std::path::{Path, PathBuf};

use super::LawRun;
use crate::scenario::{FigureKind, Scenario};
use force_figure::{SetPoint, force_figure};
use path_figure::path_figure;

pub use baseline_figure::baseline_overlay;
pub use canvas::{FIGURE_SIZE_PX, FigureError, PATH_FIGURE_SIZE_PX, drawable, tick_label};
pub use force_figure::force_error_stretches;
pub use panels::{
    PANEL_SIZE_PX, Panel, PanelKind, Threshold, panels, panels_size_px, threshold_label,
};
pub use path_figure::{PathError, path_errors};

/// Draws every figure the scenario's `[report]` table asks for into `dir` (created if
/// missing), returning the files written in the order asked. Run 0 is the scenario's own law:
/// the feature figure shows it; the force and path figures show every run.
pub fn draw(scenario: &Scenario, runs: &[LawRun], dir: &Path) -> Result<Vec<PathBuf>, FigureError> {
    let Some(first) = runs.first() else {
        return Err(FigureError::NoRuns {
            dir: dir.to_owned(),
        });
    };
    fs::create_dir_all(dir).map_err(|source| FigureError::Folder {
        dir: dir.to_owned(),
        source,
    })?;
    let report = &scenario.spec.report;
    let setpoint = SetPoint {
        newton: first.record.setpoint_n,
        kgf: scenario.spec.controller.setpoint_kgf,
    };
    let mut written = Vec::with_capacity(report.figures.len());
    for kind in &report.figures {
        let path = match kind {
            FigureKind::Force => {
                let path = dir.join("force.png");
                canvas::paint_png(&path, FIGURE_SIZE_PX, |area| {
                    force_figure(area, runs, setpoint)
                })?;
                path
            }
            FigureKind::Path => {
                let path = dir.join("path.png");
                canvas::paint_png(&path, PATH_FIGURE_SIZE_PX, |area| {
                    path_figure(area, scenario, runs)
                })?;
                path
            }
            FigureKind::Feature => feature_figure::feature_file(scenario, first, setpoint, dir)?,
        };
        written.push(path);
    }
    Ok(written)
}

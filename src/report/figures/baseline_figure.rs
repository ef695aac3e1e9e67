//! `force_vs_baseline.png`: a run's contact force over its committed baseline's, so a
//! regression shows where and how far the force moved.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::canvas::{
    Area, FIGURE_SIZE_PX, FigureError, Plot, REFERENCE_COLOUR, RUN_COLOURS, axes, chart, legend,
    legend_line, paint_png, titled,
};
use crate::report::LawRun;
use crate::report::baseline::{Baseline, FORCE_BAND_KGF};

/// Draws `force_vs_baseline.png` into `dir`: every run's contact force today over its
/// baseline's, in kgf on the baseline's grid, so a regression shows where and how far the
/// force moved. Returns the file written.
pub fn baseline_overlay(
    dir: &Path,
    baseline: &Baseline,
    runs: &[LawRun],
) -> Result<PathBuf, FigureError> {
    let path = dir.join("force_vs_baseline.png");
    let today = Baseline::of(&baseline.scenario, runs);
    paint_png(&path, FIGURE_SIZE_PX, |area| {
        overlay_figure(area, baseline, &today)
    })?;
    Ok(path)
}

/// The baseline's force traces (grey) under today's (in colour), kgf against time.
fn overlay_figure(area: &Area, baseline: &Baseline, today: &Baseline) -> Result<(), Plot> {
    let title = format!(
        "{}: contact force, baseline (grey) and today, band ±{FORCE_BAND_KGF} kgf",
        baseline.scenario
    );
    let area = titled(area, &title)?;
    let grid = baseline.grid_s;
    let traces = baseline.runs.iter().chain(&today.runs);
    let longest = traces.clone().map(|r| r.force_kgf.len()).max().unwrap_or(0);
    let f_max = traces
        .flat_map(|r| r.force_kgf.iter().copied())
        .filter(|f| f.is_finite())
        .fold(0.1, f64::max);
    let x = 0.0..(longest.max(2) - 1) as f64 * grid;
    let mut chart = chart(&area, x, 0.0..f_max * 1.12)?;
    axes(&mut chart, "time t [s]", "contact force |F| [kgf]")?;
    let points = |trace: &[f64]| -> Vec<(f64, f64)> {
        trace
            .iter()
            .enumerate()
            .map(|(k, f)| (k as f64 * grid, *f))
            .collect()
    };
    for run in &baseline.runs {
        let style = REFERENCE_COLOUR.stroke_width(3);
        chart
            .draw_series(LineSeries::new(points(&run.force_kgf), style))?
            .label(format!("{} law, baseline", run.controller))
            .legend(legend_line(style));
    }
    for (index, run) in today.runs.iter().enumerate() {
        let style = RUN_COLOURS[index % RUN_COLOURS.len()].stroke_width(1);
        chart
            .draw_series(LineSeries::new(points(&run.force_kgf), style))?
            .label(format!("{} law, today", run.controller))
            .legend(legend_line(style.stroke_width(4)));
    }
    legend(&mut chart, SeriesLabelPosition::LowerRight)
}

//! A figure of panels for a sweep's report: histograms of a metric over the variants and
//! scatters of a metric against a perturbation, each with its pass threshold, on a grid sized
//! to the panels' count so each stays legible.

use std::path::Path;

use plotters::prelude::*;

use super::canvas::{
    AXIS_DESC_PX, Area, FigureError, LEGEND_PX, Plot, RUN_COLOURS, axes, bounds, chart,
    dashed_line, font, legend, legend_line, padded, paint_png, tick_label, titled,
};

/// The size of one panel, px: a chart with ticks that do not touch and a readable title.
pub const PANEL_SIZE_PX: (u32, u32) = (640, 440);
/// Height of the figure's title above the grid, px.
const TITLE_BAND_PX: u32 = 60;
/// Bins of a [`PanelKind::Histogram`].
const HISTOGRAM_BINS: usize = 20;

/// One panel of a [`panels`] figure.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Its title.
    pub title: String,
    /// What the x axis shows, with its unit.
    pub x_desc: String,
    /// What it draws.
    pub kind: PanelKind,
    /// The pass threshold on the metric the panel shows, if the sweep sets one: a vertical
    /// line on a histogram, a horizontal one on a scatter.
    pub threshold: Option<Threshold>,
}

/// A pass threshold drawn on a panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Threshold {
    /// The bound, in the unit of the panel's metric.
    pub value: f64,
    /// What it is, e.g. `pass: ≤ 0.05 mm`.
    pub label: String,
}

/// What a [`Panel`] draws.
#[derive(Debug, Clone)]
pub enum PanelKind {
    /// A histogram of the values in 20 bins (counts on the y axis).
    Histogram(Vec<f64>),
    /// Points (x, y), with what y shows.
    Scatter {
        /// The points.
        points: Vec<(f64, f64)>,
        /// What the y axis shows, with its unit.
        y_desc: String,
    },
    /// Named lines through points (x, y), one colour each, with a legend.
    Lines {
        /// Each line's name and its points, in x order.
        series: Vec<(String, Vec<(f64, f64)>)>,
        /// What the y axis shows, with its unit.
        y_desc: String,
    },
}

/// The grid of `count` panels, (columns, rows): one column for one panel, two for more.
fn grid(count: usize) -> (u32, u32) {
    let columns = if count <= 1 { 1 } else { 2 };
    (columns, (count.max(1) as u32).div_ceil(columns))
}

/// The size of a figure of `count` panels, px: every panel [`PANEL_SIZE_PX`], under a title.
pub fn panels_size_px(count: usize) -> (u32, u32) {
    let (columns, rows) = grid(count);
    (
        columns * PANEL_SIZE_PX.0,
        rows * PANEL_SIZE_PX.1 + TITLE_BAND_PX,
    )
}

/// Draws `panels` under `title` into the PNG `path` (written whole), on a grid of
/// [`panels_size_px`].
pub fn panels(path: &Path, title: &str, panels: &[Panel]) -> Result<(), FigureError> {
    let (columns, rows) = grid(panels.len());
    paint_png(path, panels_size_px(panels.len()), |area| {
        let area = titled(area, title)?;
        let cells = area.split_evenly((rows as usize, columns as usize));
        for (panel, cell) in panels.iter().zip(&cells) {
            draw_panel(cell, panel)?;
        }
        if panels.is_empty()
            && let Some(cell) = cells.first()
        {
            no_data(cell, "")?;
        }
        Ok(())
    })
}

/// An empty panel that says it has no data to show (the axes of `x_desc` over nothing).
fn no_data(area: &Area, x_desc: &str) -> Result<(), Plot> {
    let mut chart = chart(area, 0.0..1.0, 0.0..1.0)?;
    axes(&mut chart, x_desc, "")?;
    chart.draw_series(std::iter::once(Text::new(
        "no data",
        (0.42, 0.5),
        font(AXIS_DESC_PX),
    )))?;
    Ok(())
}

fn draw_panel(area: &Area, panel: &Panel) -> Result<(), Plot> {
    let finite = |v: &f64| v.is_finite();
    let area = area.titled(&panel.title, font(LEGEND_PX))?;
    let threshold = panel.threshold.as_ref().filter(|t| t.value.is_finite());
    match &panel.kind {
        PanelKind::Histogram(values) => {
            let values: Vec<f64> = values.iter().copied().filter(finite).collect();
            if values.is_empty() {
                return no_data(&area, &panel.x_desc);
            }
            let low = values.iter().copied().fold(f64::INFINITY, f64::min);
            let high = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let (low, high) = if high > low {
                (low, high)
            } else {
                (low.min(0.0), low.max(0.0) + 1.0)
            };
            let width = (high - low) / HISTOGRAM_BINS as f64;
            let mut counts = [0usize; HISTOGRAM_BINS];
            for v in &values {
                let bin = (((v - low) / width) as usize).min(HISTOGRAM_BINS - 1);
                counts[bin] += 1;
            }
            let top = counts.iter().copied().max().unwrap_or(1).max(1) as f64 * 1.25;
            let x = with_threshold(low..high, threshold.map(|t| t.value));
            let mut chart = chart(&area, x, 0.0..top)?;
            axes(&mut chart, &panel.x_desc, "variants")?;
            chart.draw_series(counts.iter().enumerate().map(|(i, &n)| {
                let x0 = low + i as f64 * width;
                Rectangle::new([(x0, 0.0), (x0 + width, n as f64)], RUN_COLOURS[0].filled())
            }))?;
            if let Some(t) = threshold {
                dashed_line(
                    &mut chart,
                    (t.value, 0.0),
                    (t.value, top),
                    Some(t.label.clone()),
                )?;
                legend(&mut chart, SeriesLabelPosition::UpperRight)?;
            }
        }
        PanelKind::Scatter { points, y_desc } => {
            let points: Vec<(f64, f64)> = points
                .iter()
                .copied()
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .collect();
            let Some([x, y]) = bounds(points.iter().copied()) else {
                return no_data(&area, &panel.x_desc);
            };
            let x = padded(x.start, x.end, 0.05, 1e-9);
            let y = with_threshold(y, threshold.map(|t| t.value));
            let y = padded(y.start, y.end, 0.05, 1e-9);
            let mut chart = chart(&area, x.clone(), y)?;
            axes(&mut chart, &panel.x_desc, y_desc)?;
            chart.draw_series(
                points
                    .iter()
                    .map(|&p| Circle::new(p, 2, RUN_COLOURS[0].filled())),
            )?;
            if let Some(t) = threshold {
                dashed_line(
                    &mut chart,
                    (x.start, t.value),
                    (x.end, t.value),
                    Some(t.label.clone()),
                )?;
                legend(&mut chart, SeriesLabelPosition::UpperRight)?;
            }
        }
        PanelKind::Lines { series, y_desc } => {
            let finite = |(x, y): &(f64, f64)| x.is_finite() && y.is_finite();
            let all = series
                .iter()
                .flat_map(|(_, p)| p.iter().copied().filter(finite));
            let Some([x, y]) = bounds(all) else {
                return no_data(&area, &panel.x_desc);
            };
            let x = padded(x.start, x.end, 0.03, 1e-9);
            let y = with_threshold(y.start.min(0.0)..y.end, threshold.map(|t| t.value));
            let y = padded(y.start, y.end, 0.05, 1e-9);
            let mut chart = chart(&area, x.clone(), y)?;
            axes(&mut chart, &panel.x_desc, y_desc)?;
            for (index, (name, points)) in series.iter().enumerate() {
                let colour = RUN_COLOURS[index % RUN_COLOURS.len()];
                let points: Vec<(f64, f64)> = points.iter().copied().filter(finite).collect();
                chart.draw_series(points.iter().map(|&p| Circle::new(p, 4, colour.filled())))?;
                chart
                    .draw_series(LineSeries::new(points, colour.stroke_width(2)))?
                    .label(name.clone())
                    .legend(legend_line(colour.stroke_width(4)));
            }
            if let Some(t) = threshold {
                let label = Some(t.label.clone());
                dashed_line(&mut chart, (x.start, t.value), (x.end, t.value), label)?;
            }
            legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        }
    }
    Ok(())
}

/// `range` widened to take in `threshold` with a little room beyond it.
fn with_threshold(range: std::ops::Range<f64>, threshold: Option<f64>) -> std::ops::Range<f64> {
    match threshold {
        Some(t) => {
            let (low, high) = (range.start.min(t), range.end.max(t));
            padded(low, high, 0.03, 0.0)
        }
        None => range,
    }
}

/// A threshold's label: `pass: ≤ VALUE UNIT`.
pub fn threshold_label(value: f64, unit: &str) -> String {
    format!("pass: ≤ {} {unit}", tick_label(value))
}

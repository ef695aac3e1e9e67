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
/// Lines panels with more series than this list them once, in a band under the grid,
/// instead of in a legend box over each panel's data.
const MAX_SERIES_IN_PANEL: usize = 4;
/// One row of the series band, px.
const SERIES_ROW_PX: u32 = 30;
/// One column of the series band, px: a name of about forty characters and its swatch.
const SERIES_COLUMN_PX: u32 = 420;
/// Distinct colours for named lines (Tableau 10): ten lines, ten colours.
const SERIES_COLOURS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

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

/// The size of a figure of `count` panels, px: every panel [`PANEL_SIZE_PX`], under a title
/// (and over the series band, if the panels have one: [`panels`]).
pub fn panels_size_px(count: usize) -> (u32, u32) {
    let (columns, rows) = grid(count);
    (
        columns * PANEL_SIZE_PX.0,
        rows * PANEL_SIZE_PX.1 + TITLE_BAND_PX,
    )
}

/// The series a band under the grid lists once for every panel: the first Lines panel's,
/// when it has more than [`MAX_SERIES_IN_PANEL`] and every panel is a Lines panel of the
/// same series.
fn banded_series(panels: &[Panel]) -> Option<Vec<String>> {
    let names = |panel: &Panel| match &panel.kind {
        PanelKind::Lines { series, .. } => Some(
            series
                .iter()
                .map(|(name, _)| name.clone())
                .collect::<Vec<_>>(),
        ),
        _ => None,
    };
    let first = names(panels.first()?)?;
    (first.len() > MAX_SERIES_IN_PANEL && panels.iter().all(|p| names(p).as_ref() == Some(&first)))
        .then_some(first)
}

/// The series band's columns and height for `count` series on a figure `width` px wide.
fn band_px(count: usize, width: u32) -> (u32, u32) {
    let columns = (width / SERIES_COLUMN_PX).max(1);
    let rows = (count as u32).div_ceil(columns);
    (columns, rows * SERIES_ROW_PX + SERIES_ROW_PX / 2)
}

/// Draws `panels` under `title` into the PNG `path` (written whole), on a grid of
/// [`panels_size_px`]. Lines panels of many series (all alike) list their series once, in a
/// band under the grid, each with its colour and marker, so no legend hides the data.
pub fn panels(path: &Path, title: &str, panels: &[Panel]) -> Result<(), FigureError> {
    let (columns, rows) = grid(panels.len());
    let (width, height) = panels_size_px(panels.len());
    let banded = banded_series(panels);
    let (band_columns, band_height) = banded
        .as_ref()
        .map_or((1, 0), |names| band_px(names.len(), width));
    paint_png(path, (width, height + band_height), |area| {
        let area = titled(area, title)?;
        let (grid_area, band) = area.split_vertically(height - TITLE_BAND_PX);
        let cells = grid_area.split_evenly((rows as usize, columns as usize));
        for (panel, cell) in panels.iter().zip(&cells) {
            draw_panel(cell, panel, banded.is_none())?;
        }
        if let Some(names) = &banded {
            series_band(&band, names, band_columns)?;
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

/// The marker and colour of the `index`th named line: ten colours, then the same colours
/// with another marker.
fn series_style(index: usize) -> (RGBColor, usize) {
    (
        SERIES_COLOURS[index % SERIES_COLOURS.len()],
        index / SERIES_COLOURS.len(),
    )
}

/// The markers of kind `kind` (a disc, a triangle, a square, then again) at `points`.
fn draw_markers(
    chart: &mut super::canvas::Chart,
    points: &[(f64, f64)],
    kind: usize,
    colour: RGBColor,
) -> Result<(), Plot> {
    let style = colour.filled();
    match kind % 3 {
        0 => chart.draw_series(points.iter().map(|&p| Circle::new(p, 4, style)))?,
        1 => chart.draw_series(points.iter().map(|&p| TriangleMarker::new(p, 6, style)))?,
        _ => chart.draw_series(
            points
                .iter()
                .map(|&p| EmptyElement::at(p) + Rectangle::new([(-4, -4), (4, 4)], style)),
        )?,
    };
    Ok(())
}

/// Lists `names` in `columns` under the grid: each name after a swatch of its line and
/// marker.
fn series_band(area: &Area, names: &[String], columns: u32) -> Result<(), Plot> {
    let (width, _) = area.dim_in_pixel();
    let column_px = (width / columns) as i32;
    for (index, name) in names.iter().enumerate() {
        let (colour, kind) = series_style(index);
        let (column, row) = (index as u32 % columns, index as u32 / columns);
        let x = 20 + column as i32 * column_px;
        let y = (SERIES_ROW_PX / 2 + row * SERIES_ROW_PX) as i32;
        area.draw(&PathElement::new(
            vec![(x, y), (x + 36, y)],
            colour.stroke_width(3),
        ))?;
        let style = colour.filled();
        match kind % 3 {
            0 => area.draw(&Circle::new((x + 18, y), 4, style))?,
            1 => area.draw(&TriangleMarker::new((x + 18, y), 6, style))?,
            _ => area.draw(&Rectangle::new([(x + 14, y - 4), (x + 22, y + 4)], style))?,
        }
        area.draw(&Text::new(
            name.clone(),
            (x + 46, y - (LEGEND_PX / 2.0) as i32),
            font(LEGEND_PX),
        ))?;
    }
    Ok(())
}

/// Draws one panel; `legend` says whether its named lines are listed in a box on it (or in
/// the figure's series band).
fn draw_panel(area: &Area, panel: &Panel, legend_on_panel: bool) -> Result<(), Plot> {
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
                let (colour, kind) = series_style(index);
                let points: Vec<(f64, f64)> = points.iter().copied().filter(finite).collect();
                draw_markers(&mut chart, &points, kind, colour)?;
                let line = chart.draw_series(LineSeries::new(points, colour.stroke_width(2)))?;
                if legend_on_panel {
                    line.label(name.clone())
                        .legend(legend_line(colour.stroke_width(4)));
                }
            }
            if let Some(t) = threshold {
                let label = Some(t.label.clone());
                dashed_line(&mut chart, (x.start, t.value), (x.end, t.value), label)?;
            }
            if legend_on_panel || threshold.is_some() {
                legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
            }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(count: usize) -> Panel {
        Panel {
            title: String::new(),
            x_desc: String::new(),
            kind: PanelKind::Lines {
                series: (0..count)
                    .map(|i| (format!("law {i}"), vec![(0.0, i as f64)]))
                    .collect(),
                y_desc: String::new(),
            },
            threshold: None,
        }
    }

    /// Thirty lines are thirty looks: no two share both colour and marker.
    #[test]
    fn every_line_of_thirty_has_a_style_of_its_own() {
        let styles: Vec<_> = (0..30).map(series_style).collect();
        for (i, a) in styles.iter().enumerate() {
            for b in &styles[i + 1..] {
                assert_ne!(a, b);
            }
        }
    }

    /// Panels of many alike lines list them once under the grid, in as many rows as the
    /// figure's width needs; a few lines, or panels of other lines, keep their own legends.
    #[test]
    fn many_alike_lines_are_listed_once_under_the_grid() {
        let ten = [lines(10), lines(10), lines(10)];
        assert_eq!(banded_series(&ten).map(|names| names.len()), Some(10));
        let width = panels_size_px(3).0;
        let (columns, height) = band_px(10, width);
        assert_eq!(columns, width / SERIES_COLUMN_PX);
        assert_eq!(
            height,
            10_u32.div_ceil(columns) * SERIES_ROW_PX + SERIES_ROW_PX / 2
        );
        assert_eq!(banded_series(&[lines(4), lines(4)]), None);
        assert_eq!(banded_series(&[lines(10), lines(9)]), None);
    }
}

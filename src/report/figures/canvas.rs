//! The drawing surface every figure shares: the embedded font, a canvas of a given size and
//! its PNG file, and the chart pieces (ranges, axes, ticks, legends) drawn the same way in
//! every figure.

use std::io;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use nalgebra::Point2;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

use crate::output;

/// Width and height of the force, feature and baseline figures, px: large enough to read a
/// 0.01 N force step at a glance.
pub const FIGURE_SIZE_PX: (u32, u32) = (1200, 800);

/// Width and height of the path figure, px: the plan of the part above, the error along the
/// contour beneath.
pub const PATH_FIGURE_SIZE_PX: (u32, u32) = (1200, 1100);

/// Why figures could not be drawn; each names the file or folder.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// There were no runs to draw.
    #[error("{}: no runs to draw figures of", dir.display())]
    NoRuns {
        /// The folder the figures were to go to.
        dir: PathBuf,
    },
    /// The output folder could not be created.
    #[error("{}: cannot create the figure folder: {source}", dir.display())]
    Folder {
        /// The folder.
        dir: PathBuf,
        /// What the file system said.
        source: io::Error,
    },
    /// The `feature` figure was asked for without a feature of the workpiece to show.
    #[error(
        "{}: the feature figure needs report.feature to name a feature of the workpiece; it is {}",
        path.display(),
        feature.as_ref().map_or("unset".to_owned(), |f| format!("`{f}`, which it does not have"))
    )]
    Feature {
        /// The figure that was to be drawn.
        path: PathBuf,
        /// The feature named in the scenario, if any.
        feature: Option<String>,
    },
    /// Plotting failed (the font or the drawing backend).
    #[error("{}: cannot draw the figure: {message}", path.display())]
    Draw {
        /// The figure.
        path: PathBuf,
        /// What failed.
        message: String,
    },
    /// PNG encoding failed.
    #[error("{}: cannot encode the figure as PNG: {source}", path.display())]
    Encode {
        /// The figure.
        path: PathBuf,
        /// The encoder's error.
        source: png::EncodingError,
    },
    /// Writing or renaming the file failed.
    #[error("{}: cannot write the figure: {source}", path.display())]
    Write {
        /// The figure.
        path: PathBuf,
        /// What the file system said.
        source: io::Error,
    },
}

/// DejaVu Sans 2.37 (Bitstream Vera licence, `assets/fonts/DejaVuSans-LICENSE`).
const FONT_TTF: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
/// The family the embedded font is registered under, plotters' default.
const FONT_FAMILY: &str = "sans-serif";
/// Text heights, px.
pub(super) const TITLE_PX: f64 = 30.0;
pub(super) const AXIS_DESC_PX: f64 = 22.0;
const TICK_PX: f64 = 18.0;
pub(super) const LEGEND_PX: f64 = 19.0;
/// Space above the title, px.
const TITLE_TOP_PX: u32 = 14;
/// Space around a chart and for its axis labels, px.
const MARGIN_PX: u32 = 24;
const X_LABEL_AREA_PX: u32 = 60;
const Y_LABEL_AREA_PX: u32 = 90;
/// The least width a tick label gets on an axis, px: fewer ticks on a narrow chart, so
/// labels never overlap.
const TICK_SPACING_PX: u32 = 110;
/// The least height a tick label gets on an axis, px.
const TICK_SPACING_Y_PX: u32 = 45;
/// Line colours of the runs, in order (the scenario's law first).
pub(super) const RUN_COLOURS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(230, 110, 0),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];
/// A reference drawn under the data: an ideal path, a baseline.
pub(super) const REFERENCE_COLOUR: RGBColor = RGBColor(130, 130, 130);
/// A pass threshold or a set point: a dashed black line.
pub(super) const THRESHOLD_STYLE: ShapeStyle = ShapeStyle {
    color: RGBAColor(0, 0, 0, 1.0),
    filled: false,
    stroke_width: 2,
};

/// A plotting failure, as text (plotters' errors are generic over the backend).
#[derive(Debug)]
pub(super) struct Plot(pub(super) String);

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for Plot {
    fn from(error: DrawingAreaErrorKind<E>) -> Self {
        Self(error.to_string())
    }
}

/// Where a figure paints.
pub(super) type Area<'b> = DrawingArea<BitMapBackend<'b>, Shift>;
/// A chart of f64 × f64.
pub(super) type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Paints a figure of `size_px` (width, height) on white with `paint` and writes it to
/// `path` as an 8-bit RGB PNG, whole or not at all.
pub(super) fn paint_png(
    path: &Path,
    size_px: (u32, u32),
    paint: impl FnOnce(&Area) -> Result<(), Plot>,
) -> Result<(), FigureError> {
    let (width, height) = size_px;
    let mut rgb = vec![0; width as usize * height as usize * 3];
    let painted = font_registered().and_then(|()| {
        let root = BitMapBackend::with_buffer(&mut rgb, size_px).into_drawing_area();
        root.fill(&WHITE)?;
        paint(&root)?;
        root.present()?;
        Ok(())
    });
    painted.map_err(|Plot(message)| FigureError::Draw {
        path: path.to_owned(),
        message,
    })?;
    let encoded = encode_png(&rgb, size_px).map_err(|source| FigureError::Encode {
        path: path.to_owned(),
        source,
    })?;
    output::write_atomically(path, |out| out.write_all(&encoded)).map_err(|e| FigureError::Write {
        path: e.path,
        source: e.source,
    })
}

/// Registers the embedded font with plotters, once per process.
fn font_registered() -> Result<(), Plot> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok =
        *REGISTERED.get_or_init(|| register_font(FONT_FAMILY, FontStyle::Normal, FONT_TTF).is_ok());
    if ok {
        Ok(())
    } else {
        Err(Plot(
            "the embedded DejaVu Sans font does not parse".to_owned(),
        ))
    }
}

/// The embedded font at `px` pixels.
pub(super) fn font(px: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::Name(FONT_FAMILY), px, FontStyle::Normal)
}

/// `rgb` as the bytes of an 8-bit RGB PNG of `size_px`.
fn encode_png(rgb: &[u8], size_px: (u32, u32)) -> Result<Vec<u8>, png::EncodingError> {
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, size_px.0, size_px.1);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(bytes)
}

/// `area` below `title`, which sits a little under its top edge.
pub(super) fn titled<'b>(area: &Area<'b>, title: &str) -> Result<Area<'b>, Plot> {
    Ok(area
        .margin(TITLE_TOP_PX, 0, 0, 0)
        .titled(title, font(TITLE_PX))?)
}

/// `area` cut into an upper and a lower part, the upper `upper_fraction` of its height.
pub(super) fn split<'b>(area: &Area<'b>, upper_fraction: f64) -> (Area<'b>, Area<'b>) {
    let height = area.dim_in_pixel().1;
    area.split_vertically((f64::from(height) * upper_fraction).round() as u32)
}

/// A chart on `area` with the figures' margins and label areas over `x` × `y`, each made
/// [`drawable`] first: every figure goes through here, so none can hand plotters an axis it
/// cannot tick.
pub(super) fn chart<'a, 'b>(
    area: &'a Area<'b>,
    x: Range<f64>,
    y: Range<f64>,
) -> Result<Chart<'a, 'b>, Plot> {
    Ok(ChartBuilder::on(area)
        .margin(MARGIN_PX)
        .x_label_area_size(X_LABEL_AREA_PX)
        .y_label_area_size(Y_LABEL_AREA_PX)
        .build_cartesian_2d(drawable(x), drawable(y))?)
}

/// `range` as an axis can show it: an axis with a non-finite end (drawn from no data) is
/// 0..1, and one of no width (a single value, or identical ones) is widened around its
/// value by a tenth of it (±0.5 around 0). Plotters ticks an infinite axis forever, and an
/// empty one not at all.
pub fn drawable(range: Range<f64>) -> Range<f64> {
    if !(range.start.is_finite() && range.end.is_finite()) {
        return 0.0..1.0;
    }
    if range.end > range.start {
        return range;
    }
    let centre = (range.start + range.end) / 2.0;
    let half = if centre == 0.0 {
        0.5
    } else {
        centre.abs() * 0.1
    };
    (centre - half)..(centre + half)
}

/// The grid, ticks and axis descriptions of `chart`: as many ticks as fit the chart's size
/// without their labels touching, each written in its shortest form (`0.3`, not
/// `0.30000000000000004`).
pub(super) fn axes(chart: &mut Chart, x_desc: &str, y_desc: &str) -> Result<(), Plot> {
    let (width, height) = chart.plotting_area().dim_in_pixel();
    let (x_span, y_span) = (span(&chart.x_range()), span(&chart.y_range()));
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .x_labels((width / TICK_SPACING_PX).clamp(2, 12) as usize)
        .y_labels((height / TICK_SPACING_Y_PX).clamp(2, 12) as usize)
        .x_label_formatter(&|v| tick_label(on_axis(*v, x_span)))
        .y_label_formatter(&|v| tick_label(on_axis(*v, y_span)))
        .axis_desc_style(font(AXIS_DESC_PX))
        .label_style(font(TICK_PX))
        .bold_line_style(RGBColor(200, 200, 200))
        .light_line_style(RGBColor(238, 238, 238))
        .draw()?;
    Ok(())
}

/// The width of an axis's range.
fn span(range: &Range<f64>) -> f64 {
    (range.end - range.start).abs()
}

/// A tick's value as the axis means it: the rounding left in a tick computed by steps from
/// the axis's start (−1.4e-17 for the tick at 0 of an axis −0.15..0.15) is zero.
fn on_axis(value: f64, span: f64) -> f64 {
    if value.abs() < 1e-9 * span {
        0.0
    } else {
        value
    }
}

/// A tick value to six significant digits, in its shortest form.
pub fn tick_label(value: f64) -> String {
    if value == 0.0 || !value.is_finite() {
        return if value.is_finite() {
            "0".to_owned()
        } else {
            value.to_string()
        };
    }
    let rounded: f64 = format!("{value:.5e}").parse().unwrap_or(value);
    rounded.to_string()
}

/// The legend of every labelled series of `chart`, at `position`.
pub(super) fn legend<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    position: SeriesLabelPosition,
) -> Result<(), Plot> {
    chart
        .configure_series_labels()
        .position(position)
        .margin(14)
        .legend_area_size(36)
        .label_font(font(LEGEND_PX))
        .background_style(WHITE.mix(0.92))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// A short legend line of `style`.
pub(super) fn legend_line(style: ShapeStyle) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 30, y)], style)
}

/// A legend entry for a line of `style` drawn earlier: series are drawn in the order that
/// keeps the scenario's own law on top, and listed in reading order.
pub(super) fn line_legend<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    label: String,
    style: ShapeStyle,
) -> Result<(), Plot> {
    chart
        .draw_series(LineSeries::new(std::iter::empty(), style))?
        .label(label)
        .legend(legend_line(style));
    Ok(())
}

/// A dashed line from `from` to `to` in [`THRESHOLD_STYLE`], listed in the legend as `label`.
pub(super) fn dashed_line<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    from: (f64, f64),
    to: (f64, f64),
    label: Option<String>,
) -> Result<(), Plot> {
    chart.draw_series(DashedLineSeries::new([from, to], 12, 8, THRESHOLD_STYLE))?;
    if let Some(label) = label {
        chart
            .draw_series(LineSeries::new(std::iter::empty(), THRESHOLD_STYLE))?
            .label(label)
            .legend(|(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (12, 0)], THRESHOLD_STYLE)
                    + PathElement::new(vec![(18, 0), (30, 0)], THRESHOLD_STYLE)
            });
    }
    Ok(())
}

/// A range from `low` to `high` widened by `fraction` of its span on both sides (at least
/// `min_pad`).
pub(super) fn padded(low: f64, high: f64, fraction: f64, min_pad: f64) -> Range<f64> {
    let pad = ((high - low) * fraction).max(min_pad);
    (low - pad)..(high + pad)
}

/// The bounding box of `points`, or `None` if there are none.
pub(super) fn bounds(points: impl Iterator<Item = (f64, f64)>) -> Option<[Range<f64>; 2]> {
    points.fold(None, |bounds, (x, y)| {
        Some(match bounds {
            None => [x..x, y..y],
            Some([bx, by]) => [
                bx.start.min(x)..bx.end.max(x),
                by.start.min(y)..by.end.max(y),
            ],
        })
    })
}

/// A point in m as (x, y) in mm.
pub(super) fn mm(p: Point2<f64>) -> (f64, f64) {
    (p.x * 1e3, p.y * 1e3)
}

/// A length in m as mm, rounded to the micrometre (so 0.013 m prints as 13).
pub(super) fn round_mm(metres: f64) -> f64 {
    (metres * 1e6).round() / 1e3
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tick_a_rounding_away_from_zero_reads_zero() {
        // −0.15 + 3 × 0.05 in floating point.
        let tick = -0.15 + 3.0 * 0.05;
        assert_ne!(tick, 0.0);
        assert_eq!(tick_label(on_axis(tick, 0.3)), "0");
        assert_eq!(tick_label(on_axis(0.05, 0.3)), "0.05");
        assert_eq!(tick_label(on_axis(2e-12, 1e-9)), "0.000000000002");
    }
}

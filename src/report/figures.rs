//! PNG figures of a replay, drawn like the paper's: the contact force against time for every
//! law (Fig. 7), the path on the workpiece (Fig. 8) and the contact force while the tool
//! passes one feature (Fig. 9–13).
//!
//! Figures are drawn with plotters into an RGB buffer and encoded with `png`; text uses DejaVu
//! Sans embedded in the binary (`assets/fonts/`, with its licence), so a machine without
//! system fonts or fontconfig draws the same pixels. Every file is written to a hidden
//! temporary file in the same folder and renamed onto its name, so a figure is either whole
//! or absent.

use std::fs;
use std::io;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use nalgebra::{Point2, Vector2};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontStyle, register_font};

use super::LawRun;
use crate::output;
use crate::report::baseline::{Baseline, FORCE_BAND_KGF};
use crate::report::path::first_contact;
use crate::runner::TraceRow;
use crate::scenario::{FigureKind, Scenario};
use crate::workpiece::{Contour, Feature, SegmentKind};

/// Width and height of every figure, px: large enough to read a 0.01 N force step and a
/// 0.1 mm path detail at a glance.
pub const FIGURE_SIZE_PX: (u32, u32) = (1200, 800);

/// DejaVu Sans 2.37 (Bitstream Vera licence, `assets/fonts/DejaVuSans-LICENSE`).
const FONT_TTF: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
/// The family the embedded font is registered under, plotters' default.
const FONT_FAMILY: &str = "sans-serif";
/// Text heights, px.
const TITLE_PX: f64 = 30.0;
const AXIS_DESC_PX: f64 = 22.0;
const TICK_PX: f64 = 18.0;
const LEGEND_PX: f64 = 19.0;
const MARK_PX: f64 = 28.0;
/// Distance of a feature's name from its dot on the wall, px.
const MARK_OFFSET_PX: f64 = 26.0;
/// Least spacing of the points of the measured tool-centre path as drawn, px.
const INNER_STEP_PX: f64 = 2.0;
/// Space above the title, px.
const TITLE_TOP_PX: u32 = 14;
/// Space around a chart and for its axis labels, px.
const MARGIN_PX: u32 = 24;
const X_LABEL_AREA_PX: u32 = 60;
const Y_LABEL_AREA_PX: u32 = 90;
/// Line colours of the runs, in order (the scenario's law first).
const RUN_COLOURS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(230, 110, 0),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];
/// The set point's dashed line.
const SETPOINT_STYLE: ShapeStyle = ShapeStyle {
    color: RGBAColor(0, 0, 0, 1.0),
    filled: false,
    stroke_width: 2,
};
/// The compensated (outer) path.
const OUTER_COLOUR: RGBColor = RGBColor(214, 39, 40);
/// The ideal tool-centre path.
const IDEAL_COLOUR: RGBColor = RGBColor(130, 130, 130);
/// The span of a feature's window in the feature figure.
const WINDOW_COLOUR: RGBColor = RGBColor(255, 190, 60);
/// Spacing of the points that draw an exact contour, m.
const CONTOUR_STEP_M: f64 = 0.2e-3;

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

/// Draws every figure the scenario's `[report]` table asks for into `dir` (created if
/// missing), returning the files written in the order asked. Run 0 is the scenario's own law:
/// the path and feature figures show it; the force figure overlays every run.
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
                let rgb = render(&path, |area| force_figure(area, runs, setpoint))?;
                write_png(&path, &rgb)?;
                path
            }
            FigureKind::Path => {
                let path = dir.join("path.png");
                let rgb = render(&path, |area| path_figure(area, scenario, first))?;
                write_png(&path, &rgb)?;
                path
            }
            FigureKind::Feature => feature_file(scenario, first, setpoint, dir)?,
        };
        written.push(path);
    }
    Ok(written)
}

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
    let rgb = render(&path, |area| overlay_figure(area, baseline, &today))?;
    write_png(&path, &rgb)?;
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
        let style = IDEAL_COLOUR.stroke_width(3);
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

/// Draws and writes `feature_<name>.png` for the scenario's `report.feature`.
fn feature_file(
    scenario: &Scenario,
    run: &LawRun,
    setpoint: SetPoint,
    dir: &Path,
) -> Result<PathBuf, FigureError> {
    let name = scenario.spec.report.feature.as_deref();
    let contour = scenario.workpiece.contour();
    let path = dir.join(format!("feature_{}.png", name.unwrap_or("")));
    let Some(feature) = name.and_then(|n| contour.feature(n)) else {
        return Err(FigureError::Feature {
            path,
            feature: name.map(str::to_owned),
        });
    };
    let view = FeatureView {
        contour,
        feature,
        window_m: scenario.workpiece.feature_window(),
        margin_s: scenario.spec.report.feature_margin_s,
    };
    let rgb = render(&path, |area| feature_figure(area, run, &view, setpoint))?;
    write_png(&path, &rgb)?;
    Ok(path)
}

/// The force set point, in both units the legend shows.
#[derive(Debug, Clone, Copy)]
struct SetPoint {
    newton: f64,
    kgf: f64,
}

impl SetPoint {
    /// The legend's text, e.g. "set point 0.55 kgf = 5.3937 N".
    fn label(self) -> String {
        format!("set point {} kgf = {:.4} N", self.kgf, self.newton)
    }
}

/// What the feature figure shows: which feature, how wide its window is along the wall, m,
/// and how much time around it, s.
struct FeatureView<'a> {
    contour: &'a Contour,
    feature: &'a Feature,
    window_m: f64,
    margin_s: f64,
}

/// A plotting failure, as text (plotters' errors are generic over the backend).
#[derive(Debug)]
struct Plot(String);

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for Plot {
    fn from(error: DrawingAreaErrorKind<E>) -> Self {
        Self(error.to_string())
    }
}

type Area<'b> = DrawingArea<BitMapBackend<'b>, Shift>;
type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Paints a figure of [`FIGURE_SIZE_PX`] on white with `paint` and returns its RGB pixels.
fn render(
    path: &Path,
    paint: impl FnOnce(&Area) -> Result<(), Plot>,
) -> Result<Vec<u8>, FigureError> {
    let (width, height) = FIGURE_SIZE_PX;
    let mut rgb = vec![0; width as usize * height as usize * 3];
    let painted = font_registered().and_then(|()| {
        let root = BitMapBackend::with_buffer(&mut rgb, FIGURE_SIZE_PX).into_drawing_area();
        root.fill(&WHITE)?;
        paint(&root)?;
        root.present()?;
        Ok(())
    });
    painted.map_err(|Plot(message)| FigureError::Draw {
        path: path.to_owned(),
        message,
    })?;
    Ok(rgb)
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
fn font(px: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::Name(FONT_FAMILY), px, FontStyle::Normal)
}

/// Encodes `rgb` as an 8-bit RGB PNG of [`FIGURE_SIZE_PX`] and writes it to `path`
/// atomically.
fn write_png(path: &Path, rgb: &[u8]) -> Result<(), FigureError> {
    let encoded = encode_png(rgb).map_err(|source| FigureError::Encode {
        path: path.to_owned(),
        source,
    })?;
    output::write_atomically(path, |out| out.write_all(&encoded)).map_err(|e| FigureError::Write {
        path: e.path,
        source: e.source,
    })
}

/// `rgb` as the bytes of an 8-bit RGB PNG of [`FIGURE_SIZE_PX`].
fn encode_png(rgb: &[u8]) -> Result<Vec<u8>, png::EncodingError> {
    let (width, height) = FIGURE_SIZE_PX;
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(bytes)
}

/// `area` below `title`, which sits a little under its top edge.
fn titled<'b>(area: &Area<'b>, title: &str) -> Result<Area<'b>, Plot> {
    Ok(area
        .margin(TITLE_TOP_PX, 0, 0, 0)
        .titled(title, font(TITLE_PX))?)
}

/// A chart on `area` with the figures' margins and label areas over `x` × `y`, each made
/// [`drawable`] first: every figure goes through here, so none can hand plotters an axis it
/// cannot tick.
fn chart<'a, 'b>(area: &'a Area<'b>, x: Range<f64>, y: Range<f64>) -> Result<Chart<'a, 'b>, Plot> {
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

/// The grid, ticks and axis descriptions of `chart`.
fn axes(chart: &mut Chart, x_desc: &str, y_desc: &str) -> Result<(), Plot> {
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .axis_desc_style(font(AXIS_DESC_PX))
        .label_style(font(TICK_PX))
        .bold_line_style(RGBColor(200, 200, 200))
        .light_line_style(RGBColor(238, 238, 238))
        .draw()?;
    Ok(())
}

/// The legend of every labelled series of `chart`, at `position`.
fn legend<'a, 'b: 'a>(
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
fn legend_line(style: ShapeStyle) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 30, y)], style)
}

/// The set point as a dashed horizontal line across `x`, unlabelled: draw it before the
/// data, which lies on it, and list it with [`setpoint_legend`].
fn setpoint_line(chart: &mut Chart, setpoint: SetPoint, x: &Range<f64>) -> Result<(), Plot> {
    chart.draw_series(DashedLineSeries::new(
        [(x.start, setpoint.newton), (x.end, setpoint.newton)],
        12,
        8,
        SETPOINT_STYLE,
    ))?;
    Ok(())
}

/// The legend entry of [`setpoint_line`], in kgf and N.
fn setpoint_legend<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>, setpoint: SetPoint) -> Result<(), Plot> {
    chart
        .draw_series(LineSeries::new(std::iter::empty(), SETPOINT_STYLE))?
        .label(setpoint.label())
        .legend(|(x, y)| {
            EmptyElement::at((x, y))
                + PathElement::new(vec![(0, 0), (12, 0)], SETPOINT_STYLE)
                + PathElement::new(vec![(18, 0), (30, 0)], SETPOINT_STYLE)
        });
    Ok(())
}

/// A legend entry for a line of `style` drawn earlier: series are drawn in the order that
/// keeps the scenario's own law on top, and listed in reading order.
fn line_legend<'a, 'b: 'a>(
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

/// A range from `low` to `high` widened by `fraction` of its span on both sides (at least
/// `min_pad`).
fn padded(low: f64, high: f64, fraction: f64, min_pad: f64) -> Range<f64> {
    let pad = ((high - low) * fraction).max(min_pad);
    (low - pad)..(high + pad)
}

/// (time s, |F| N) of `rows`.
fn force_points(rows: &[TraceRow]) -> impl Iterator<Item = (f64, f64)> + '_ {
    rows.iter().map(|r| (r.time_s, r.contact_force_n()))
}

/// Fig. 7: |F| against time for every run, with the set point.
fn force_figure(area: &Area, runs: &[LawRun], setpoint: SetPoint) -> Result<(), Plot> {
    let laws: Vec<&str> = runs.iter().map(|r| r.law.as_str()).collect();
    let title = match laws.as_slice() {
        [law] => format!("Contact force against time, {law} law"),
        _ => format!("Contact force against time: {}", laws.join(" vs ")),
    };
    let area = titled(area, &title)?;
    let rows = runs.iter().flat_map(|r| &r.record.rows);
    let t_end = rows.clone().map(|r| r.time_s).fold(0.0, f64::max).max(1.0);
    let f_max = rows
        .map(TraceRow::contact_force_n)
        .fold(setpoint.newton, f64::max);
    let x = 0.0..t_end;
    let mut chart = chart(&area, x.clone(), 0.0..f_max * 1.12)?;
    axes(&mut chart, "time t [s]", "contact force |F| [N]")?;
    setpoint_line(&mut chart, setpoint, &x)?;
    // One pixel wide: a thicker polyline through several samples per pixel column grows
    // spikes at its joins.
    let style = |index: usize| RUN_COLOURS[index % RUN_COLOURS.len()].stroke_width(1);
    for (index, run) in runs.iter().enumerate().rev() {
        chart.draw_series(LineSeries::new(
            force_points(&run.record.rows),
            style(index),
        ))?;
    }
    for (index, run) in runs.iter().enumerate() {
        line_legend(
            &mut chart,
            format!("{} law", run.law),
            style(index).stroke_width(4),
        )?;
    }
    setpoint_legend(&mut chart, setpoint)?;
    legend(&mut chart, SeriesLabelPosition::LowerRight)
}

/// Points of `contour` every [`CONTOUR_STEP_M`] and at every segment end (so sharp corners
/// are drawn sharp), closed, in mm.
fn contour_mm(contour: &Contour) -> Vec<(f64, f64)> {
    let mut points: Vec<(f64, f64)> = (0..contour.segments().len())
        .filter_map(|index| contour.segment_span(index))
        .flat_map(|(start, end)| {
            let steps = ((end - start) / CONTOUR_STEP_M).ceil().max(1.0) as usize;
            (0..steps).map(move |i| start + (end - start) * i as f64 / steps as f64)
        })
        .map(|s| mm(contour.point_at(s).position))
        .collect();
    if let Some(&first) = points.first() {
        points.push(first);
    }
    points
}

/// A point in m as (x, y) in mm.
fn mm(p: Point2<f64>) -> (f64, f64) {
    (p.x * 1e3, p.y * 1e3)
}

/// `points` without those closer than `min_step` to the last one kept (the last point is
/// always kept): a thick line through sub-pixel steps grows spikes at its joins.
fn thinned(points: &[(f64, f64)], min_step: f64) -> Vec<(f64, f64)> {
    let mut kept: Vec<(f64, f64)> = Vec::with_capacity(points.len());
    for (index, &p) in points.iter().enumerate() {
        let far = kept
            .last()
            .is_none_or(|q| (p.0 - q.0).hypot(p.1 - q.1) >= min_step);
        if far || index + 1 == points.len() {
            kept.push(p);
        }
    }
    kept
}

/// The bounding box of `points`, mm, or `None` if there are none.
fn bounds(points: impl Iterator<Item = (f64, f64)>) -> Option<[Range<f64>; 2]> {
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

/// Ranges around the box `[x, y]` whose mm per pixel are equal on a plot of `size_px`.
fn equal_scale(x: &Range<f64>, y: &Range<f64>, size_px: (u32, u32)) -> (Range<f64>, Range<f64>) {
    let (width, height) = (f64::from(size_px.0.max(1)), f64::from(size_px.1.max(1)));
    let mm_per_px = ((x.end - x.start) / width).max((y.end - y.start) / height);
    let centre = ((x.start + x.end) / 2.0, (y.start + y.end) / 2.0);
    let (half_w, half_h) = (mm_per_px * width / 2.0, mm_per_px * height / 2.0);
    (
        (centre.0 - half_w)..(centre.0 + half_w),
        (centre.1 - half_h)..(centre.1 + half_h),
    )
}

/// Fig. 8: the exact contour, the ideal and measured (inner) tool-centre paths, the
/// compensated (outer) wall path of `run`, and the features marked at their middles.
fn path_figure(area: &Area, scenario: &Scenario, run: &LawRun) -> Result<(), Plot> {
    let area = titled(
        area,
        &format!(
            "Path on the workpiece ({} law): inner tool-centre path, outer compensated path",
            run.law
        ),
    )?;
    let workpiece = &scenario.workpiece;
    let wall = contour_mm(workpiece.contour());
    let ideal = contour_mm(workpiece.tool_path());
    let rows = &run.record.rows;
    let from = first_contact(rows).unwrap_or(0);
    let inner: Vec<(f64, f64)> = rows[from..]
        .iter()
        .map(|r| mm(r.tool_centre_t.xy()))
        .collect();
    let outer: Vec<(f64, f64)> = run
        .path
        .samples
        .iter()
        .filter_map(|s| s.kept_point())
        .map(mm)
        .collect();
    let all = wall.iter().chain(&inner).chain(&outer).copied();
    let [bx, by] = bounds(all).unwrap_or([0.0..1.0, 0.0..1.0]);
    let span = (bx.end - bx.start).max(by.end - by.start).max(1.0);
    let (bx, by) = (
        padded(bx.start, bx.end, 0.0, 0.08 * span),
        padded(by.start, by.end, 0.0, 0.08 * span),
    );
    let size = chart(&area, 0.0..1.0, 0.0..1.0)?
        .plotting_area()
        .dim_in_pixel();
    let (x, y) = equal_scale(&bx, &by, size);
    let inner = thinned(
        &inner,
        INNER_STEP_PX * (x.end - x.start) / f64::from(size.0.max(1)),
    );
    let mut chart = chart(&area, x, y)?;
    axes(&mut chart, "x [mm] (workpiece frame)", "y [mm]")?;

    let outer_style = OUTER_COLOUR.filled();
    chart
        .draw_series(outer.iter().map(|&p| Circle::new(p, 2, outer_style)))?
        .label(format!(
            "outer path: compensated wall points kept ({})",
            outer.len()
        ))
        .legend(legend_line(OUTER_COLOUR.stroke_width(5)));
    let wall_style = BLACK.stroke_width(1);
    chart
        .draw_series(LineSeries::new(wall, wall_style))?
        .label("exact wall contour")
        .legend(legend_line(wall_style));
    let ideal_style = IDEAL_COLOUR.stroke_width(2);
    chart
        .draw_series(LineSeries::new(ideal, ideal_style))?
        .label(format!(
            "ideal tool-centre path (wall offset by r = {} mm)",
            round_mm(workpiece.tool_radius())
        ))
        .legend(legend_line(ideal_style));
    let inner_style = RUN_COLOURS[0].stroke_width(4);
    chart
        .draw_series(LineSeries::new(inner, inner_style))?
        .label("inner path: measured tool centre")
        .legend(legend_line(inner_style));
    feature_marks(&mut chart, workpiece.contour())?;
    legend(&mut chart, SeriesLabelPosition::UpperRight)
}

/// A dot on the wall at each feature's middle and its name just outside the pocket.
fn feature_marks(chart: &mut Chart, contour: &Contour) -> Result<(), Plot> {
    let label_style = TextStyle::from(font(MARK_PX)).pos(Pos::new(HPos::Center, VPos::Center));
    let marks = contour.features().iter().map(|feature| {
        let middle = (feature.s_start + feature.s_end) / 2.0;
        let outward = outward_normal(contour, middle) * MARK_OFFSET_PX;
        let offset = (outward.x.round() as i32, -outward.y.round() as i32);
        EmptyElement::at(mm(contour.point_at(middle).position))
            + Circle::new((0, 0), 5, BLACK.filled())
            + Text::new(feature.name.clone(), offset, label_style.clone())
    });
    chart.draw_series(marks)?;
    Ok(())
}

/// The unit normal out of the pocket at arc length `s` m: the mean of the walls' normals just
/// before and after it, so a sharp corner gets its bisector.
fn outward_normal(contour: &Contour, s: f64) -> Vector2<f64> {
    const NUDGE_M: f64 = 1e-6;
    let sum =
        contour.point_at(s - NUDGE_M).inward_normal + contour.point_at(s + NUDGE_M).inward_normal;
    -sum.try_normalize(1e-9).unwrap_or(Vector2::y())
}

/// A length in m as mm, rounded to the micrometre (so 0.013 m prints as 13).
fn round_mm(metres: f64) -> f64 {
    (metres * 1e6).round() / 1e3
}

/// "concave 90° corner", "concave arc r 10 mm", "straight wall 40 mm".
fn describe(contour: &Contour, feature: &Feature) -> String {
    let bend = |turn: f64| if turn > 0.0 { "concave" } else { "convex" };
    match contour.segments().get(feature.segment).map(|s| s.kind) {
        Some(SegmentKind::Corner { angle }) => {
            format!("{} {:.0}° corner", bend(angle), angle.abs().to_degrees())
        }
        Some(SegmentKind::Arc { radius, sweep }) => {
            format!("{} arc r {} mm", bend(sweep), round_mm(radius))
        }
        Some(SegmentKind::Line { length }) => format!("straight wall {} mm", round_mm(length)),
        None => "feature".to_owned(),
    }
}

/// The longest stretch of time, s, in which the tool centre of a period after first contact
/// has its closest wall point within `view`'s feature window; `None` if it never has.
fn feature_pass(rows: &[TraceRow], view: &FeatureView) -> Option<Range<f64>> {
    let from = first_contact(rows)?;
    let near = |row: &TraceRow| {
        let s = view.contour.closest_point(row.tool_centre_t.xy()).s;
        view.contour
            .feature_at(s, view.window_m)
            .is_some_and(|f| f.name == view.feature.name)
    };
    let mut best: Option<Range<f64>> = None;
    let mut current: Option<Range<f64>> = None;
    for row in &rows[from..] {
        current = if near(row) {
            Some(current.map_or(row.time_s..row.time_s, |c| c.start..row.time_s))
        } else {
            None
        };
        if let Some(c) = &current
            && best
                .as_ref()
                .is_none_or(|b| c.end - c.start > b.end - b.start)
        {
            best = Some(c.clone());
        }
    }
    best
}

/// Fig. 9–13: |F| against time while `run`'s tool passes the feature, the feature window's
/// time span shaded, with the set point.
fn feature_figure(
    area: &Area,
    run: &LawRun,
    view: &FeatureView,
    setpoint: SetPoint,
) -> Result<(), Plot> {
    let rows = &run.record.rows;
    let pass = feature_pass(rows, view);
    let title = format!(
        "Contact force at {} ({}), {} law{}",
        view.feature.name,
        describe(view.contour, view.feature),
        run.law,
        if pass.is_none() {
            ": the tool never got there"
        } else {
            ""
        }
    );
    let area = titled(area, &title)?;
    let last_s = rows.last().map_or(1.0, |r| r.time_s);
    let shown = pass.as_ref().map_or(0.0..last_s.max(1.0), |p| {
        (p.start - view.margin_s)..(p.end + view.margin_s)
    });
    let shown_rows = &rows[rows.partition_point(|r| r.time_s < shown.start)
        ..rows.partition_point(|r| r.time_s <= shown.end)];
    let (low, high) = force_points(shown_rows)
        .map(|(_, f)| f)
        .fold((setpoint.newton, setpoint.newton), |(lo, hi), f| {
            (lo.min(f), hi.max(f))
        });
    let data = padded(low, high, 0.15, 0.0);
    let band = padded(
        setpoint.newton,
        setpoint.newton,
        0.0,
        0.05 * setpoint.newton,
    );
    let y = data.start.min(band.start).max(0.0)..data.end.max(band.end);
    let x = padded(shown.start, shown.end, 0.0, 1e-3);
    let mut chart = chart(&area, x.clone(), y.clone())?;
    axes(&mut chart, "time t [s]", "contact force |F| [N]")?;
    if let Some(pass) = &pass {
        let fill = WINDOW_COLOUR.mix(0.3).filled();
        chart
            .draw_series([Rectangle::new(
                [(pass.start, y.start), (pass.end, y.end)],
                fill,
            )])?
            .label(format!(
                "tool within {} mm of {} along the wall",
                round_mm(view.window_m),
                view.feature.name
            ))
            .legend(move |(x, y)| Rectangle::new([(x, y - 8), (x + 30, y + 8)], fill));
    }
    setpoint_line(&mut chart, setpoint, &x)?;
    let style = RUN_COLOURS[0].stroke_width(2);
    chart
        .draw_series(LineSeries::new(force_points(shown_rows), style))?
        .label(format!("measured |F|, {} law", run.law))
        .legend(legend_line(style.stroke_width(4)));
    setpoint_legend(&mut chart, setpoint)?;
    legend(&mut chart, SeriesLabelPosition::UpperRight)
}

/// One panel of a [`panels`] figure.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Its title.
    pub title: String,
    /// What the x axis shows, with its unit.
    pub x_desc: String,
    /// What it draws.
    pub kind: PanelKind,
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
}

/// Bins of a [`PanelKind::Histogram`].
const HISTOGRAM_BINS: usize = 20;

/// Draws `panels` on a grid of two columns under `title` into the PNG `path` (written whole).
pub fn panels(path: &Path, title: &str, panels: &[Panel]) -> Result<(), FigureError> {
    let rows = panels.len().div_ceil(2).max(1);
    let rgb = render(path, |area| {
        let area = titled(area, title)?;
        let cells = area.split_evenly((rows, 2));
        for (panel, cell) in panels.iter().zip(&cells) {
            draw_panel(cell, panel)?;
        }
        Ok(())
    })?;
    write_png(path, &rgb)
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
    match &panel.kind {
        PanelKind::Histogram(values) => {
            let values: Vec<f64> = values.iter().copied().filter(finite).collect();
            if values.is_empty() {
                return no_data(&area, &panel.x_desc);
            }
            let low = values.iter().copied().fold(f64::INFINITY, f64::min);
            let high = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let (low, high) = if low.is_finite() && high > low {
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
            let top = counts.iter().copied().max().unwrap_or(1).max(1) as f64;
            let mut chart = chart(&area, low..high, 0.0..top * 1.1)?;
            axes(&mut chart, &panel.x_desc, "variants")?;
            chart.draw_series(counts.iter().enumerate().map(|(i, &n)| {
                let x0 = low + i as f64 * width;
                Rectangle::new([(x0, 0.0), (x0 + width, n as f64)], RUN_COLOURS[0].filled())
            }))?;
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
            let y = padded(y.start, y.end, 0.05, 1e-9);
            let mut chart = chart(&area, x, y)?;
            axes(&mut chart, &panel.x_desc, y_desc)?;
            chart.draw_series(
                points
                    .iter()
                    .map(|&p| Circle::new(p, 2, RUN_COLOURS[0].filled())),
            )?;
        }
    }
    Ok(())
}

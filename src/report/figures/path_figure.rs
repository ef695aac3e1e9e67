//! Fig. 8: the path on the workpiece (the exact wall, the ideal and measured tool-centre
//! paths and the rebuilt wall points of every law), and beneath it the error that is too
//! small to see there: each rebuilt point's distance to the exact wall along the contour.

use std::ops::Range;

use nalgebra::Vector2;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::canvas::{
    Area, Chart, LEGEND_PX, Plot, REFERENCE_COLOUR, RUN_COLOURS, axes, bounds, chart, font, legend,
    legend_line, mm, padded, round_mm, split, titled,
};
use crate::report::LawRun;
use crate::report::path::first_contact;
use crate::scenario::Scenario;
use crate::workpiece::Contour;

/// Text height of a feature's name on the plan, px.
const MARK_PX: f64 = 28.0;
/// Distance of a feature's name from its dot on the wall, px.
const MARK_OFFSET_PX: f64 = 26.0;
/// Least spacing of the points of the measured tool-centre path as drawn, px.
const INNER_STEP_PX: f64 = 2.0;
/// Spacing of the points that draw an exact contour, m.
const CONTOUR_STEP_M: f64 = 0.2e-3;
/// The share of the figure's height the plan takes; the error panel the rest.
const PLAN_FRACTION: f64 = 0.62;
/// The rebuilt (outer) wall points of each run, in run order.
const OUTER_COLOURS: [RGBColor; 4] = [
    RGBColor(214, 39, 40),
    RGBColor(140, 86, 75),
    RGBColor(23, 190, 207),
    RGBColor(188, 189, 34),
];
/// A sample the rejection filter left out.
const REJECTED_COLOUR: RGBColor = RGBColor(150, 150, 150);
/// The stretches of wall around a sharp corner, left out of "away from sharp corners".
const NEAR_CORNER_COLOUR: RGBColor = RGBColor(235, 235, 235);

/// One rebuilt wall point of a run as the error panel draws it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathError {
    /// Arc length along the exact wall of the point's closest wall point, mm, from the
    /// contour's start.
    pub s_mm: f64,
    /// The point's signed distance to the exact wall, mm: positive into the material
    /// (outside the pocket), negative into the pocket.
    pub error_mm: f64,
    /// Whether the rejection filter kept the point (a kept point's |error| is the trace's
    /// `path_error_m`).
    pub kept: bool,
}

/// Every in-contact sample of `run` that has a rebuilt wall point, kept or rejected, with
/// where along `contour` it lies and how far off it is.
pub fn path_errors(contour: &Contour, run: &LawRun) -> Vec<PathError> {
    run.path
        .samples
        .iter()
        .filter_map(|sample| {
            let point = sample.compensated_t?;
            let closest = contour.closest_point(point);
            Some(PathError {
                s_mm: closest.s * 1e3,
                error_mm: closest.signed_distance * 1e3,
                kept: sample.kept_point().is_some(),
            })
        })
        .collect()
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

/// Fig. 8 for every run (Fig. 7's scenario has two laws): the plan above, the error along
/// the contour below.
pub(super) fn path_figure(area: &Area, scenario: &Scenario, runs: &[LawRun]) -> Result<(), Plot> {
    let laws: Vec<&str> = runs.iter().map(|r| r.law.as_str()).collect();
    let area = titled(
        area,
        &format!(
            "Path on the workpiece ({} law): tool-centre path and rebuilt wall",
            laws.join(" vs ")
        ),
    )?;
    let (upper, lower) = split(&area, PLAN_FRACTION);
    plan(&upper, scenario, runs)?;
    error_panel(&lower, scenario, runs)
}

/// The plan: the exact contour, the ideal tool-centre path, each run's measured (inner)
/// tool-centre path and its kept rebuilt (outer) wall points, and the features marked.
fn plan(area: &Area, scenario: &Scenario, runs: &[LawRun]) -> Result<(), Plot> {
    let workpiece = &scenario.workpiece;
    let wall = contour_mm(workpiece.contour());
    let ideal = contour_mm(workpiece.tool_path());
    let inner: Vec<Vec<(f64, f64)>> = runs
        .iter()
        .map(|run| {
            let rows = &run.record.rows;
            let from = first_contact(rows).unwrap_or(rows.len());
            rows[from..]
                .iter()
                .map(|r| mm(r.tool_centre_t.xy()))
                .collect()
        })
        .collect();
    let outer: Vec<Vec<(f64, f64)>> = runs
        .iter()
        .map(|run| {
            run.path
                .samples
                .iter()
                .filter_map(|s| s.kept_point())
                .map(mm)
                .collect()
        })
        .collect();
    let all = wall
        .iter()
        .chain(inner.iter().flatten())
        .chain(outer.iter().flatten())
        .copied();
    let [bx, by] = bounds(all).unwrap_or([0.0..1.0, 0.0..1.0]);
    let span = (bx.end - bx.start).max(by.end - by.start).max(1.0);
    let (bx, by) = (
        padded(bx.start, bx.end, 0.0, 0.08 * span),
        padded(by.start, by.end, 0.0, 0.08 * span),
    );
    let size = chart(area, 0.0..1.0, 0.0..1.0)?
        .plotting_area()
        .dim_in_pixel();
    let (x, y) = equal_scale(&bx, &by, size);
    let min_step = INNER_STEP_PX * (x.end - x.start) / f64::from(size.0.max(1));
    let mut chart = chart(area, x, y)?;
    axes(&mut chart, "x [mm] (workpiece frame)", "y [mm]")?;

    for (index, points) in outer.iter().enumerate() {
        let colour = OUTER_COLOURS[index % OUTER_COLOURS.len()];
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 2, colour.filled())))?
            .label(format!(
                "rebuilt wall, {} law ({} points kept)",
                runs[index].law,
                points.len()
            ))
            .legend(legend_line(colour.stroke_width(5)));
    }
    let wall_style = BLACK.stroke_width(1);
    chart
        .draw_series(LineSeries::new(wall, wall_style))?
        .label("exact wall contour")
        .legend(legend_line(wall_style));
    let ideal_style = REFERENCE_COLOUR.stroke_width(2);
    chart
        .draw_series(LineSeries::new(ideal, ideal_style))?
        .label(format!(
            "ideal tool-centre path (wall offset by r = {} mm)",
            round_mm(workpiece.tool_radius())
        ))
        .legend(legend_line(ideal_style));
    for (index, points) in inner.iter().enumerate().rev() {
        let style =
            RUN_COLOURS[index % RUN_COLOURS.len()].stroke_width(if index == 0 { 4 } else { 2 });
        chart
            .draw_series(LineSeries::new(thinned(points, min_step), style))?
            .label(format!("measured tool centre, {} law", runs[index].law))
            .legend(legend_line(style));
    }
    feature_marks(&mut chart, workpiece.contour())?;
    legend(&mut chart, SeriesLabelPosition::UpperRight)
}

/// The error along the contour: every run's rebuilt points (kept in the run's colour,
/// rejected in grey, clipped to the panel), the stretches around sharp corners that "away
/// from sharp corners" leaves out shaded, and every feature named at its middle.
fn error_panel(area: &Area, scenario: &Scenario, runs: &[LawRun]) -> Result<(), Plot> {
    let contour = scenario.workpiece.contour();
    let errors: Vec<Vec<PathError>> = runs.iter().map(|run| path_errors(contour, run)).collect();
    let largest_kept = errors
        .iter()
        .flatten()
        .filter(|e| e.kept)
        .map(|e| e.error_mm.abs())
        .fold(0.0, f64::max);
    let half = padded(0.0, largest_kept, 0.25, 0.005).end;
    let perimeter_mm = contour.perimeter() * 1e3;
    let x = 0.0..perimeter_mm;
    // Room beneath the data for the legend.
    let bottom = -2.2 * half;
    let mut chart = chart(area, x.clone(), bottom..half)?;
    axes(
        &mut chart,
        "arc length along the wall s [mm]",
        "rebuilt wall − exact wall [mm]",
    )?;
    let window_mm = scenario.workpiece.feature_window() * 1e3;
    let shade = NEAR_CORNER_COLOUR.filled();
    let corners: Vec<f64> = contour.sharp_corners().iter().map(|s| s * 1e3).collect();
    chart
        .draw_series(corners.iter().flat_map(|&s| {
            // A window that wraps past either end of the contour is drawn on both ends.
            [s - perimeter_mm, s, s + perimeter_mm].map(|centre| {
                Rectangle::new(
                    [
                        ((centre - window_mm).max(x.start), bottom),
                        ((centre + window_mm).min(x.end), half),
                    ],
                    shade,
                )
            })
        }))?
        .label(format!(
            "within {} mm of a sharp corner (not in \"away\")",
            round_mm(window_mm * 1e-3)
        ))
        .legend(move |(x, y)| Rectangle::new([(x, y - 8), (x + 30, y + 8)], shade));
    chart.draw_series(LineSeries::new(
        [(x.start, 0.0), (x.end, 0.0)],
        BLACK.stroke_width(1),
    ))?;
    let clip = |e: f64| e.clamp(-half, half);
    let rejected: Vec<(f64, f64)> = errors
        .iter()
        .flatten()
        .filter(|e| !e.kept)
        .map(|e| (e.s_mm, clip(e.error_mm)))
        .collect();
    chart
        .draw_series(
            rejected
                .iter()
                .map(|&p| Cross::new(p, 3, REJECTED_COLOUR.stroke_width(1))),
        )?
        .label(format!(
            "rejected by the filter ({}; clipped to the panel)",
            rejected.len()
        ))
        .legend(|(x, y)| Cross::new((x + 15, y), 4, REJECTED_COLOUR.stroke_width(2)));
    for (index, run_errors) in errors.iter().enumerate().rev() {
        let colour = OUTER_COLOURS[index % OUTER_COLOURS.len()];
        chart
            .draw_series(
                run_errors
                    .iter()
                    .filter(|e| e.kept)
                    .map(|e| Circle::new((e.s_mm, e.error_mm), 2, colour.filled())),
            )?
            .label(format!("kept, {} law", runs[index].law))
            .legend(legend_line(colour.stroke_width(5)));
    }
    let label_style = TextStyle::from(font(LEGEND_PX)).pos(Pos::new(HPos::Center, VPos::Top));
    chart.draw_series(contour.features().iter().map(|feature| {
        let middle = (feature.s_start + feature.s_end) / 2.0 * 1e3;
        EmptyElement::at((middle, half))
            + PathElement::new(vec![(0, 0), (0, 8)], BLACK.stroke_width(2))
            + Text::new(feature.name.clone(), (0, 10), label_style.clone())
    }))?;
    legend(&mut chart, SeriesLabelPosition::LowerRight)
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

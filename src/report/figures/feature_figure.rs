//! Fig. 9–13: the contact force while the tool passes one feature of the wall, the time
//! the tool spends within the feature's window shaded.

use std::ops::Range;
use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::canvas::{
    Area, FIGURE_SIZE_PX, FigureError, Plot, RUN_COLOURS, axes, chart, legend, legend_line, padded,
    paint_png, round_mm, titled,
};
use super::force_figure::{SetPoint, force_points, setpoint_line};
use crate::report::LawRun;
use crate::report::path::first_contact;
use crate::runner::TraceRow;
use crate::scenario::Scenario;
use crate::workpiece::{Contour, Feature, SegmentKind};

/// The span of a feature's window.
const WINDOW_COLOUR: RGBColor = RGBColor(255, 190, 60);

/// Draws and writes `feature_<name>.png` for the scenario's `report.feature`.
pub(super) fn feature_file(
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
    paint_png(&path, FIGURE_SIZE_PX, |area| {
        feature_figure(area, run, &view, setpoint)
    })?;
    Ok(path)
}

/// What the feature figure shows: which feature, how wide its window is along the wall, m,
/// and how much time around it, s.
struct FeatureView<'a> {
    contour: &'a Contour,
    feature: &'a Feature,
    window_m: f64,
    margin_s: f64,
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
    legend(&mut chart, SeriesLabelPosition::UpperRight)
}

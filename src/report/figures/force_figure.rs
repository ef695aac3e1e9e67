//! Fig. 7: the contact force against time for every law, and beneath it the force error
//! e(k) at the scale it lives at.

use std::ops::Range;

use plotters::prelude::*;

use super::canvas::{
    Area, Chart, Plot, RUN_COLOURS, THRESHOLD_STYLE, axes, chart, dashed_line, legend, line_legend,
    padded, split, titled,
};
use crate::controller::PhaseKind;
use crate::report::LawRun;
use crate::report::path::loop_start;
use crate::runner::TraceRow;

/// The share of the force figure's height the absolute force takes; the error panel the rest.
const FORCE_PANEL_FRACTION: f64 = 0.6;

/// The force set point, in both units the legend shows.
#[derive(Debug, Clone, Copy)]
pub(super) struct SetPoint {
    /// N.
    pub(super) newton: f64,
    /// kgf, as the scenario gives it.
    pub(super) kgf: f64,
}

impl SetPoint {
    /// The legend's text, e.g. "set point 0.55 kgf = 5.3937 N".
    fn label(self) -> String {
        format!("set point {} kgf = {:.4} N", self.kgf, self.newton)
    }
}

/// The set point as a dashed horizontal line across `x`, listed in the legend: draw it
/// before the data, which lies on it.
pub(super) fn setpoint_line<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    setpoint: SetPoint,
    x: &Range<f64>,
) -> Result<(), Plot> {
    dashed_line(
        chart,
        (x.start, setpoint.newton),
        (x.end, setpoint.newton),
        Some(setpoint.label()),
    )
}

/// (time s, |F| N) of `rows`.
pub(super) fn force_points(rows: &[TraceRow]) -> impl Iterator<Item = (f64, f64)> + '_ {
    rows.iter().map(|r| (r.time_s, r.contact_force_n()))
}

/// The controller's force error e(k) = F_set − F_n, N, against time, s, over each stretch of
/// periods in contact (phase `tracking`): one line per stretch, since out of contact e(k) is
/// the whole set point and would hide the error's own scale.
pub fn force_error_stretches(rows: &[TraceRow]) -> Vec<Vec<(f64, f64)>> {
    let mut stretches: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut in_contact = false;
    for row in rows {
        let tracking = row.phase == PhaseKind::Tracking;
        if tracking {
            if !in_contact {
                stretches.push(Vec::new());
            }
            if let Some(stretch) = stretches.last_mut() {
                stretch.push((row.time_s, row.error_n));
            }
        }
        in_contact = tracking;
    }
    stretches
}

/// Fig. 7: |F| against time for every run with the set point, and e(k) in contact beneath.
pub(super) fn force_figure(area: &Area, runs: &[LawRun], setpoint: SetPoint) -> Result<(), Plot> {
    let laws: Vec<&str> = runs.iter().map(|r| r.law.as_str()).collect();
    let title = match laws.as_slice() {
        [law] => format!("Contact force against time, {law} law"),
        _ => format!("Contact force against time: {}", laws.join(" vs ")),
    };
    let area = titled(area, &title)?;
    let (upper, lower) = split(&area, FORCE_PANEL_FRACTION);
    let rows = runs.iter().flat_map(|r| &r.record.rows);
    let t_end = rows.clone().map(|r| r.time_s).fold(0.0, f64::max).max(1.0);
    let f_max = rows
        .map(TraceRow::contact_force_n)
        .fold(setpoint.newton, f64::max);
    let x = 0.0..t_end;
    let mut chart = chart(&upper, x.clone(), 0.0..f_max * 1.12)?;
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
    legend(&mut chart, SeriesLabelPosition::LowerRight)?;
    error_panel(&lower, runs, x)
}

/// e(k) of every run in contact against time over `x`, around a zero line. The range is set
/// by the largest error once the loop has settled ([`loop_start`]): the first contact's
/// transient (e(k) falls from the whole set point) runs off the panel, clipped at its edge.
fn error_panel(area: &Area, runs: &[LawRun], x: Range<f64>) -> Result<(), Plot> {
    let stretches: Vec<Vec<Vec<(f64, f64)>>> = runs
        .iter()
        .map(|run| force_error_stretches(&run.record.rows))
        .collect();
    let largest = runs
        .iter()
        .flat_map(|run| {
            let rows = &run.record.rows;
            let settled = loop_start(rows, run.record.setpoint_n).unwrap_or(rows.len());
            rows[settled..]
                .iter()
                .filter(|r| r.phase == PhaseKind::Tracking)
                .map(|r| r.error_n.abs())
        })
        .filter(|e| e.is_finite())
        .fold(0.0, f64::max);
    let half = padded(0.0, largest, 0.15, 0.01).end;
    // Room beneath the data for the legend.
    let mut chart = chart(area, x.clone(), (-1.9 * half)..half)?;
    axes(&mut chart, "time t [s]", "e(k) [N]")?;
    chart.draw_series(LineSeries::new(
        [(x.start, 0.0), (x.end, 0.0)],
        THRESHOLD_STYLE.stroke_width(1),
    ))?;
    for (index, run_stretches) in stretches.iter().enumerate().rev() {
        let style = RUN_COLOURS[index % RUN_COLOURS.len()].stroke_width(1);
        for stretch in run_stretches {
            let clipped = stretch.iter().map(|&(t, e)| (t, e.clamp(-half, half)));
            chart.draw_series(LineSeries::new(clipped, style))?;
        }
    }
    for (index, run) in runs.iter().enumerate() {
        let style = RUN_COLOURS[index % RUN_COLOURS.len()].stroke_width(4);
        line_legend(
            &mut chart,
            format!("force error in contact e(k) = F_set − F_n, {} law", run.law),
            style,
        )?;
    }
    legend(&mut chart, SeriesLabelPosition::LowerRight)
}

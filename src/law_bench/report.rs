//! The benchmark's files: `report.json`, `report.md` and the plots of each law against the
//! feed.

use std::path::{Path, PathBuf};

use super::{BenchReport, Cell, DelayReport, FEEDS_MM_S, worst_of};
use crate::output;
use crate::report::figures::{self, Panel, PanelKind, Threshold};
use crate::report::{ReportFilesError, table_end, table_number};

/// Writes `report.json`, `report.md`, `force_vs_feed.png` and `loop_time_vs_feed.png` into
/// `dir` (created), each whole; returns the files written.
pub fn write(dir: &Path, report: &BenchReport) -> Result<Vec<PathBuf>, ReportFilesError> {
    output::create_dir(dir)?;
    let json = dir.join("report.json");
    output::write_json(&json, report)?;
    let markdown = dir.join("report.md");
    let table = table(report);
    output::write_atomically(&markdown, |out| out.write_all(table.as_bytes()))?;
    // The worst over the set, or no point at all when a cell has no figure (it could not
    // run): a line must not look better for a scenario it left out.
    let worst = |law: &str, feed: f64, metric: fn(&Cell) -> f64| -> f64 {
        worst_of(
            report
                .cells
                .iter()
                .filter(|c| c.law == law && c.feed_mm_s == feed)
                .map(metric),
        )
    };
    let lines = |metric: fn(&Cell) -> f64| -> Vec<(String, Vec<(f64, f64)>)> {
        report
            .laws
            .iter()
            .map(|l| {
                let points = FEEDS_MM_S
                    .iter()
                    .map(|&feed| (feed, worst(&l.law, feed, metric)))
                    .collect();
                (format!("{} law", l.law), points)
            })
            .collect()
    };
    let c = report.constraints;
    let threshold = |value: f64, unit: &str| {
        Some(Threshold {
            value,
            label: figures::threshold_label(value, unit),
        })
    };
    let force = dir.join("force_vs_feed.png");
    figures::panels(
        &force,
        "Each law against the feed: the worst scenario of the set",
        &[
            Panel {
                title: "force RMS error".to_owned(),
                x_desc: "feed [mm/s]".to_owned(),
                kind: PanelKind::Lines {
                    series: lines(|c| c.force_rms_error_n),
                    y_desc: "force RMS error [N]".to_owned(),
                },
                threshold: threshold(c.max_force_rms_n, "N"),
            },
            Panel {
                title: "largest force error".to_owned(),
                x_desc: "feed [mm/s]".to_owned(),
                kind: PanelKind::Lines {
                    series: lines(|c| c.force_max_abs_error_n),
                    y_desc: "max |e| [N]".to_owned(),
                },
                threshold: threshold(c.max_abs_error_n, "N"),
            },
            Panel {
                title: "path error away from sharp corners".to_owned(),
                x_desc: "feed [mm/s]".to_owned(),
                kind: PanelKind::Lines {
                    series: lines(|c| c.path_away_max_mm),
                    y_desc: "path away, max [mm]".to_owned(),
                },
                threshold: threshold(c.max_path_away_mm, "mm"),
            },
        ],
    )?;
    let first = report.scenarios.first().cloned().unwrap_or_default();
    let loop_time = dir.join("loop_time_vs_feed.png");
    let series = report
        .laws
        .iter()
        .map(|l| {
            let points = report
                .cells
                .iter()
                .filter(|c| c.law == l.law && c.scenario == first)
                .map(|c| (c.feed_mm_s, c.loop_time_s))
                .collect();
            (format!("{} law", l.law), points)
        })
        .collect();
    figures::panels(
        &loop_time,
        "Loop time against the feed",
        &[Panel {
            title: format!("simulated time to close {first}"),
            x_desc: "feed [mm/s]".to_owned(),
            kind: PanelKind::Lines {
                series,
                y_desc: "loop time [s]".to_owned(),
            },
            threshold: None,
        }],
    )?;
    Ok(vec![json, markdown, force, loop_time])
}

/// The report as Markdown: each law's highest feed, then one row per cell.
pub fn table(report: &BenchReport) -> String {
    let c = report.constraints;
    let mut out = format!(
        "constraints on every scenario ({}): completed, force RMS ≤ {} N, max |e| ≤ {} N, path away from sharp corners ≤ {} mm, contact losses ≤ {}\n\n",
        report.scenarios.join(", "),
        c.max_force_rms_n,
        c.max_abs_error_n,
        c.max_path_away_mm,
        c.max_contact_losses
    );
    out.push_str("| law | highest feed meeting the constraints |\n|---|---|\n");
    for law in &report.laws {
        let feed = law
            .highest_feed_mm_s
            .map_or("none".to_owned(), |f| format!("{f} mm/s"));
        out.push_str(&format!("| {} | {feed} |\n", law.law));
    }
    if let Some(delay) = &report.delay {
        out.push_str(&delay_table(delay));
    }
    out.push_str(
        "\n| law | feed mm/s | scenario | end | force RMS N | max abs error N | true normal RMS N | path away RMS mm | path away max mm | loop time s | contact losses | meets |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for cell in &report.cells {
        let end = table_end(cell.stop_reason.as_deref());
        out.push_str(&format!(
            "| {} | {} | {} | {end} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            cell.law,
            cell.feed_mm_s,
            cell.scenario,
            table_number(cell.force_rms_error_n, 4),
            table_number(cell.force_max_abs_error_n, 3),
            cell.true_normal_rms_n
                .map_or("-".to_owned(), |v| table_number(v, 4)),
            table_number(cell.path_away_rms_mm, 4),
            table_number(cell.path_away_max_mm, 4),
            table_number(cell.loop_time_s, 2),
            cell.contact_losses,
            if cell.meets { "yes" } else { "no" }
        ));
    }
    out
}

/// The delay axis and the preset arm as Markdown: each entrant's margin and its results on
/// the preset, then the preset's cells.
fn delay_table(delay: &DelayReport) -> String {
    let mut out = format!(
        "\nAt {} mm/s: the largest command delay (`drive.command_delay_ms`, rungs of 5 ms up to 100 ms) up to which each law meets the constraints at every rung, and each law on the preset arm (`drive.preset = \"{}\"`)\n\n| law | delay margin | first failing delay | preset arm: meets | preset arm: meets but the path | preset arm: worst force RMS N | preset arm: worst path away max mm |\n|---|---|---|---|---|---|---|\n",
        delay.feed_mm_s, delay.preset
    );
    let ms = |value: Option<f64>, none: &str| value.map_or(none.to_owned(), |v| format!("{v} ms"));
    for law in &delay.laws {
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} |\n",
            law.law,
            ms(law.margin_ms, "none"),
            ms(law.fails_at_ms, "above 100 ms"),
            if law.meets_on_preset { "yes" } else { "no" },
            if law.meets_force_on_preset {
                "yes"
            } else {
                "no"
            },
            table_number(law.preset_force_rms_n, 4),
            table_number(law.preset_path_away_max_mm, 4),
        ));
    }
    out.push_str("\n| law | scenario | preset arm: end | force RMS N | max abs error N | path away max mm | contact losses | meets |\n|---|---|---|---|---|---|---|---|\n");
    for cell in &delay.preset_cells {
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} |\n",
            cell.law,
            cell.scenario,
            table_end(cell.stop_reason.as_deref()),
            table_number(cell.force_rms_error_n, 4),
            table_number(cell.force_max_abs_error_n, 3),
            table_number(cell.path_away_max_mm, 4),
            cell.contact_losses,
            if cell.meets { "yes" } else { "no" }
        ));
    }
    out
}

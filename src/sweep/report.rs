//! The report of a sweep: the pass rate with its 95 % confidence interval (Wilson's score
//! interval, right also near 0 and 100 %), p50/p95/p99/max of each figure, the Spearman rank
//! correlation of each figure with each perturbation (robust to the figures' long tails and
//! to non-linear but monotone effects), and the worst ten variants with the command that
//! replays each alone. Written as `report.json`, `report.md` (the table) and two PNG figures.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::outcome::{SweepDir, VariantResult};
use crate::output;
use crate::report::ReportFilesError;
use crate::report::figures::{self, Panel, PanelKind, Threshold};

/// Percentiles of one figure over the variants that have it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Percentiles {
    /// Median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
}

/// One of the worst variants.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Worst {
    /// Its index.
    pub index: usize,
    /// Whether it passed.
    pub pass: bool,
    /// What it broke.
    pub failures: Vec<String>,
    /// Its force RMS error, N.
    pub force_rms_error_n: Option<f64>,
    /// Its largest path error away from sharp corners, mm.
    pub path_away_max_mm: Option<f64>,
    /// Its perturbed values.
    pub values: BTreeMap<String, f64>,
    /// The controller that made its run (see [`VariantResult::controller`]).
    pub controller: Option<String>,
    /// The command that replays it alone with that controller (with the viewer, for the
    /// scenario's own law).
    pub replay: String,
}

/// The whole report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepReport {
    /// The sweep's name.
    pub name: String,
    /// The sweep's folder, as it was given.
    pub dir: PathBuf,
    /// The controllers whose runs the results hold, each named once, in order of name.
    pub controllers: Vec<String>,
    /// Variants planned.
    pub variants: usize,
    /// Variants with a result.
    pub done: usize,
    /// Variants whose run could not be made.
    pub failed: usize,
    /// Variants that passed.
    pub passed: usize,
    /// Whether no variant has figures yet (none has run, or none could): the percentiles,
    /// sensitivities and figures are then of no data, and `sweep report` exits 3.
    pub empty: bool,
    /// passed / done.
    pub pass_rate: f64,
    /// Wilson 95 % interval of the pass rate.
    pub pass_rate_ci95: [f64; 2],
    /// Percentiles of each figure.
    pub figures: BTreeMap<&'static str, Percentiles>,
    /// Spearman's ρ of each figure (outer key) with each perturbation (inner key); `None`
    /// (JSON `null`) where it is undefined: fewer than three variants, or either side constant.
    pub sensitivity: BTreeMap<&'static str, BTreeMap<String, Option<f64>>>,
    /// The ten worst variants: those that failed first, then the largest path error.
    pub worst: Vec<Worst>,
}

/// Builds the report of `results`, the results of `sweep` read once
/// ([`SweepDir::results`]).
pub fn build(sweep: &SweepDir, results: &[VariantResult], exe: &Path) -> SweepReport {
    let results: Vec<(usize, &VariantResult)> = results.iter().map(|r| (r.index, r)).collect();
    let done = results.len();
    let failed = results.iter().filter(|(_, r)| r.error.is_some()).count();
    let passed = results.iter().filter(|(_, r)| r.pass).count();
    let with_metrics: Vec<(usize, &VariantResult)> = results
        .iter()
        .filter(|(_, r)| r.metrics.is_some())
        .copied()
        .collect();
    let names = with_metrics
        .first()
        .and_then(|(_, r)| r.metrics.as_ref())
        .map(|m| m.named().map(|(name, _)| name).to_vec())
        .unwrap_or_default();
    let column = |k: usize| -> Vec<f64> {
        with_metrics
            .iter()
            .filter_map(|(_, r)| r.metrics.as_ref().map(|m| m.named()[k].1))
            .collect()
    };
    let keys: Vec<String> = sweep
        .sweep
        .perturbations
        .iter()
        .map(|p| p.key.clone())
        .collect();
    let perturbed = |key: &str| -> Vec<f64> {
        with_metrics
            .iter()
            .map(|(i, _)| {
                sweep.variants[*i]
                    .values
                    .get(key)
                    .copied()
                    .unwrap_or(f64::NAN)
            })
            .collect()
    };
    let mut figures = BTreeMap::new();
    let mut sensitivity = BTreeMap::new();
    for (k, name) in names.iter().enumerate() {
        let values = column(k);
        figures.insert(*name, percentiles(&values));
        let rhos = keys
            .iter()
            .map(|key| (key.clone(), spearman(&perturbed(key), &values)))
            .collect();
        sensitivity.insert(*name, rhos);
    }
    let mut ranked: Vec<&(usize, &VariantResult)> = results.iter().collect();
    ranked.sort_by(|(_, a), (_, b)| {
        let path = |r: &VariantResult| {
            r.metrics
                .as_ref()
                .map_or(f64::INFINITY, |m| m.path_away_max_mm)
        };
        a.pass.cmp(&b.pass).then(path(b).total_cmp(&path(a)))
    });
    let worst = ranked
        .into_iter()
        .take(10)
        .map(|(index, r)| Worst {
            index: *index,
            pass: r.pass,
            failures: r.failures.clone(),
            force_rms_error_n: r.metrics.as_ref().map(|m| m.force_rms_error_n),
            path_away_max_mm: r.metrics.as_ref().map(|m| m.path_away_max_mm),
            values: sweep.variants[*index].values.clone(),
            controller: r.controller.clone(),
            replay: replay_command(sweep, *index, r, exe),
        })
        .collect();
    let controllers: BTreeSet<String> = results
        .iter()
        .filter_map(|(_, r)| r.controller.clone())
        .collect();
    SweepReport {
        name: sweep.sweep.name.clone(),
        dir: sweep.dir.clone(),
        controllers: controllers.into_iter().collect(),
        variants: sweep.variants.len(),
        done,
        failed,
        passed,
        empty: with_metrics.is_empty(),
        pass_rate: if done > 0 {
            passed as f64 / done as f64
        } else {
            0.0
        },
        pass_rate_ci95: wilson(passed, done),
        figures,
        sensitivity,
        worst,
    }
}

/// The command that replays variant `index` alone with the controller of its `result`: its
/// own replay command (a Python factory's), else `exe run FILE --spawn`, the viewer open.
fn replay_command(sweep: &SweepDir, index: usize, result: &VariantResult, exe: &Path) -> String {
    let file = sweep.dir.join(&sweep.variants[index].scenario_file);
    match &result.replay_with {
        Some(command) => command.replace("{scenario}", &file.display().to_string()),
        None => format!("{} run {} --spawn", exe.display(), file.display()),
    }
}

/// Writes `report.json`, `report.md`, `histograms.png` and `sensitivity.png` (drawn from
/// `results`) into the sweep folder; returns the files written.
pub fn write(
    sweep: &SweepDir,
    results: &[VariantResult],
    report: &SweepReport,
) -> Result<Vec<PathBuf>, ReportFilesError> {
    let dir = &sweep.dir;
    let json = dir.join("report.json");
    output::write_json(&json, report)?;
    let markdown = dir.join("report.md");
    let table = table(report);
    output::write_atomically(&markdown, |out| out.write_all(table.as_bytes()))?;

    let metric = |name: &str| -> Vec<(usize, f64)> {
        results
            .iter()
            .filter_map(|r| {
                let value = r.metrics.as_ref()?.figure(name)?;
                Some((r.index, value))
            })
            .collect()
    };
    let pass = &sweep.sweep.pass;
    let main = [
        (
            "force_rms_error_n",
            "force RMS error",
            "N",
            pass.max_force_rms_n,
        ),
        (
            "path_away_max_mm",
            "path error away from sharp corners, max",
            "mm",
            pass.max_path_away_mm,
        ),
        (
            "true_normal_rms_n",
            "true normal-force RMS error",
            "N",
            pass.max_true_normal_rms_n,
        ),
        ("sim_time_s", "loop time", "s", None),
    ];
    let histograms: Vec<Panel> = main
        .iter()
        .map(|&(name, what, unit, bound)| Panel {
            title: format!("{what} ({name})"),
            x_desc: format!("{what} [{unit}]"),
            kind: PanelKind::Histogram(metric(name).into_iter().map(|(_, v)| v).collect()),
            threshold: bound.map(|value| Threshold {
                value,
                label: figures::threshold_label(value, unit),
            }),
        })
        .collect();
    let histogram_file = dir.join("histograms.png");
    figures::panels(
        &histogram_file,
        &format!("{}: {} variants", report.name, report.done),
        &histograms,
    )?;
    let path_by_index: BTreeMap<usize, f64> = metric("path_away_max_mm").into_iter().collect();
    let scatter: Vec<Panel> = sweep
        .sweep
        .perturbations
        .iter()
        .map(|p| Panel {
            title: format!("path error away from sharp corners against {}", p.key),
            x_desc: p.key.clone(),
            threshold: pass.max_path_away_mm.map(|value| Threshold {
                value,
                label: figures::threshold_label(value, "mm"),
            }),
            kind: PanelKind::Scatter {
                points: sweep
                    .variants
                    .iter()
                    .filter_map(|v| Some((*v.values.get(&p.key)?, *path_by_index.get(&v.index)?)))
                    .collect(),
                y_desc: "path error away, max [mm]".to_owned(),
            },
        })
        .collect();
    let sensitivity_file = dir.join("sensitivity.png");
    figures::panels(
        &sensitivity_file,
        &format!("{}: path error against each perturbation", report.name),
        &scatter,
    )?;
    Ok(vec![json, markdown, histogram_file, sensitivity_file])
}

/// The report as a README-style table; its first line says so when there is nothing to
/// report yet.
pub fn table(report: &SweepReport) -> String {
    let mut out = String::new();
    if report.empty {
        out.push_str(&format!(
            "sweep {}: no variant has figures yet ({} of {} variants done, {} could not run): nothing to report\n\n",
            report.name, report.done, report.variants, report.failed
        ));
    }
    out.push_str(&format!(
        "sweep {}: {} of {} variants done ({} could not run); passed {} = {:.1} % (95 % CI {:.1}–{:.1} %)\n\n",
        report.name,
        report.done,
        report.variants,
        report.failed,
        report.passed,
        100.0 * report.pass_rate,
        100.0 * report.pass_rate_ci95[0],
        100.0 * report.pass_rate_ci95[1],
    ));
    out.push_str(&format!("controller: {}\n\n", controllers(report)));
    out.push_str("| figure | p50 | p95 | p99 | max |\n|---|---|---|---|---|\n");
    let cell = |v: f64| {
        if v.is_finite() {
            format!("{v:.4}")
        } else {
            "no data".to_owned()
        }
    };
    for (name, p) in &report.figures {
        out.push_str(&format!(
            "| {name} | {} | {} | {} | {} |\n",
            cell(p.p50),
            cell(p.p95),
            cell(p.p99),
            cell(p.max)
        ));
    }
    if let Some(first) = report.sensitivity.values().next() {
        out.push_str("\nSpearman's ρ of each figure with each perturbation:\n\n| figure |");
        for key in first.keys() {
            out.push_str(&format!(" {key} |"));
        }
        out.push_str("\n|---|");
        out.push_str(&"---|".repeat(first.len()));
        out.push('\n');
        for (name, rhos) in &report.sensitivity {
            out.push_str(&format!("| {name} |"));
            for rho in rhos.values() {
                match rho {
                    Some(rho) => out.push_str(&format!(" {rho:+.2} |")),
                    None => out.push_str(" undefined |"),
                }
            }
            out.push('\n');
        }
    }
    out.push_str("\nWorst variants:\n\n| index | pass | force RMS N | path max away mm | what failed | replay |\n|---|---|---|---|---|---|\n");
    for w in &report.worst {
        let number = |v: Option<f64>| v.map_or("—".to_owned(), |v| format!("{v:.4}"));
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} | `{}` |\n",
            w.index,
            if w.pass { "yes" } else { "no" },
            number(w.force_rms_error_n),
            number(w.path_away_max_mm),
            w.failures.join("; "),
            w.replay
        ));
    }
    out
}

/// Nearest-rank percentiles (the values need not be sorted); NaN when empty.
fn percentiles(values: &[f64]) -> Percentiles {
    let mut sorted: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let at = |q: f64| {
        if sorted.is_empty() {
            f64::NAN
        } else {
            let rank = (q * sorted.len() as f64).ceil() as usize;
            sorted[rank.clamp(1, sorted.len()) - 1]
        }
    };
    Percentiles {
        p50: at(0.50),
        p95: at(0.95),
        p99: at(0.99),
        max: at(1.0),
    }
}

/// Wilson's score interval for `k` successes in `n` trials at 95 % (z = 1.96).
pub fn wilson(k: usize, n: usize) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let z = 1.959_963_984_540_054;
    let (n, p) = (n as f64, k as f64 / n as f64);
    let centre = p + z * z / (2.0 * n);
    let spread = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
    let denominator = 1.0 + z * z / n;
    [
        ((centre - spread) / denominator).max(0.0),
        ((centre + spread) / denominator).min(1.0),
    ]
}

/// Spearman's rank correlation of `x` and `y` (pairs with a non-finite value left out; ties
/// get their mean rank); `None`, undefined, when either is constant or fewer than three pairs
/// remain.
pub fn spearman(x: &[f64], y: &[f64]) -> Option<f64> {
    let pairs: Vec<(f64, f64)> = x
        .iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| (*a, *b))
        .collect();
    if pairs.len() < 3 {
        return None;
    }
    let rx = ranks(&pairs.iter().map(|p| p.0).collect::<Vec<_>>());
    let ry = ranks(&pairs.iter().map(|p| p.1).collect::<Vec<_>>());
    let mean = (pairs.len() as f64 + 1.0) / 2.0;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in rx.iter().zip(&ry) {
        sxy += (a - mean) * (b - mean);
        sxx += (a - mean) * (a - mean);
        syy += (b - mean) * (b - mean);
    }
    (sxx > 0.0 && syy > 0.0).then(|| sxy / (sxx * syy).sqrt())
}

/// Ranks 1 … n, ties sharing their mean rank.
fn ranks(values: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let mut ranks = vec![0.0; values.len()];
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && values[order[j + 1]] == values[order[i]] {
            j += 1;
        }
        let rank = (i + j) as f64 / 2.0 + 1.0;
        for &k in &order[i..=j] {
            ranks[k] = rank;
        }
        i = j + 1;
    }
    ranks
}

/// The controllers a report's results name, joined; `—` when none does.
fn controllers(report: &SweepReport) -> String {
    if report.controllers.is_empty() {
        "—".to_owned()
    } else {
        report.controllers.join(", ")
    }
}

/// The Markdown table that puts sweeps side by side: for each (named by its sweep, its folder
/// and its controllers, so two runs of one sweep file tell apart), its variants done, the
/// pass rate with its 95 % interval, and the path away from sharp corners and the force RMS
/// at their median and 95th percentile.
pub fn comparison(reports: &[SweepReport]) -> String {
    let mut text = String::from(
        "| sweep | folder | controller | done | passed | pass rate (95 % CI) | path away max p50 / p95 mm | force RMS p50 / p95 N |\n|---|---|---|---|---|---|---|---|\n",
    );
    let percentiles = |report: &SweepReport, figure: &str| {
        report
            .figures
            .get(figure)
            .map_or("—".to_owned(), |p| format!("{:.4} / {:.4}", p.p50, p.p95))
    };
    for report in reports {
        let [low, high] = report.pass_rate_ci95;
        text += &format!(
            "| {} | {} | {} | {} of {} | {} | {:.1} % ({:.1}–{:.1} %) | {} | {} |\n",
            report.name,
            report.dir.display(),
            controllers(report),
            report.done,
            report.variants,
            report.passed,
            report.pass_rate * 100.0,
            low * 100.0,
            high * 100.0,
            percentiles(report, "path_away_max_mm"),
            percentiles(report, "force_rms_error_n"),
        );
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_the_textbook_interval() {
        // 8 of 10 at 95 %: 0.490 – 0.943 (Wilson 1927, as tabulated by Newcombe 1998).
        let [low, high] = wilson(8, 10);
        assert!(
            (low - 0.4902).abs() < 1e-3 && (high - 0.9433).abs() < 1e-3,
            "{low} {high}"
        );
        let [low, high] = wilson(0, 20);
        assert!(low == 0.0 && (high - 0.1611).abs() < 1e-3, "{high}");
    }

    #[test]
    fn spearman_sees_monotone_relations_and_ties() {
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        let rho = |y: &[f64]| spearman(&x, y).unwrap();
        assert!((rho(&[1.0, 4.0, 9.0, 16.0, 25.0]) - 1.0).abs() < 1e-12);
        assert!((rho(&[5.0, 4.0, 3.0, 2.0, 1.0]) + 1.0).abs() < 1e-12);
        // Ranks with a tie: x 1..5, y = [1, 2, 2, 4, 5] → ρ = 0.9747.
        let tied = rho(&[1.0, 2.0, 2.0, 4.0, 5.0]);
        assert!((tied - 0.974_679).abs() < 1e-5, "{tied}");
        // Undefined, and said so: a constant side, too few pairs.
        assert_eq!(spearman(&x, &[3.0; 5]), None);
        assert_eq!(spearman(&x[..2], &[1.0, 2.0]), None);
    }

    #[test]
    fn percentiles_use_the_nearest_rank() {
        let values: Vec<f64> = (1..=100).map(f64::from).collect();
        let p = percentiles(&values);
        assert_eq!((p.p50, p.p95, p.p99, p.max), (50.0, 95.0, 99.0, 100.0));
    }
}

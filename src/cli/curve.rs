//! `scorbot-sim controller-curve`: the step law's transfer curve and its fuzzy sets, so an
//! engineer can see what the sets do before running anything.

use std::collections::BTreeMap;
use std::io::Write;

use serde::Serialize;

use crate::controller::{ErrorTerm, RULES, StepLaw, StepTerm, Trapezoid};

/// Points on the uniform part of the curve's grid; the sets' breakpoints are added to it, so
/// every kink of the curve is sampled exactly.
const GRID_POINTS: usize = 4001;

/// Output format of the curve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CurveFormat {
    /// `error_n,step_m` rows.
    Csv,
    /// One object with the sets, the rules and the curve.
    Json,
}

#[derive(Serialize)]
struct CurveDocument {
    error_sets: BTreeMap<&'static str, Vec<[f64; 2]>>,
    step_sets: BTreeMap<&'static str, Vec<[f64; 2]>>,
    rules: BTreeMap<&'static str, &'static str>,
    curve: Vec<[f64; 2]>,
}

/// The force errors at which the curve is sampled, N: a uniform grid over the error universe
/// (or ±2 set points for the constant law) plus every error-set breakpoint inside it.
fn error_grid(law: &StepLaw, setpoint_n: f64) -> Vec<f64> {
    let (half_width, breakpoints): (f64, Vec<f64>) = match law {
        StepLaw::Fuzzy(fuzzy) => {
            let sets = fuzzy.sets();
            let points = sets
                .error_sets_n
                .iter()
                .flat_map(Trapezoid::breakpoints_x)
                .collect();
            (sets.error_universe_n, points)
        }
        StepLaw::Constant(_) => (2.0 * setpoint_n, vec![0.0]),
    };
    let uniform = (0..GRID_POINTS)
        .map(|i| -half_width + 2.0 * half_width * i as f64 / (GRID_POINTS - 1) as f64);
    let mut grid: Vec<f64> = uniform
        .chain(breakpoints.into_iter().filter(|e| e.abs() <= half_width))
        .collect();
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    grid
}

/// Writes the curve of `law` in `format` to `out`.
pub fn write_curve(
    law: &StepLaw,
    setpoint_n: f64,
    format: CurveFormat,
    out: &mut impl Write,
) -> std::io::Result<()> {
    let curve: Vec<[f64; 2]> = error_grid(law, setpoint_n)
        .into_iter()
        .map(|e| [e, law.step_m(e)])
        .collect();
    match format {
        CurveFormat::Csv => {
            writeln!(out, "error_n,step_m")?;
            for [e, step] in &curve {
                writeln!(out, "{e},{step}")?;
            }
        }
        CurveFormat::Json => {
            let mut document = CurveDocument {
                error_sets: BTreeMap::new(),
                step_sets: BTreeMap::new(),
                rules: BTreeMap::new(),
                curve,
            };
            if let StepLaw::Fuzzy(fuzzy) = law {
                let points = |t: &Trapezoid| t.breakpoints().map(|(x, mu)| [x, mu]).collect();
                for term in ErrorTerm::ALL {
                    document
                        .error_sets
                        .insert(term.name(), points(fuzzy.sets().error_set(term)));
                }
                for term in StepTerm::ALL {
                    document
                        .step_sets
                        .insert(term.name(), points(fuzzy.sets().step_set(term)));
                }
                for (input, output) in RULES {
                    document.rules.insert(input.name(), output.name());
                }
            }
            serde_json::to_writer_pretty(&mut *out, &document)?;
            writeln!(out)?;
        }
    }
    Ok(())
}

//! `scorbot-sim bench-laws`: the benchmark of the normal laws ([`crate::law_bench`]) from
//! the command line: the scenario set, the constraints' flags, the printout.

use std::path::{Path, PathBuf};

use super::stdout::outln;
use crate::law_bench::{Constraints, Entrant, FEEDS_MM_S, LAWS, bench, delay_axis, variant, write};
use crate::scenario::Scenario;

/// The paper's part (run both ways round), the hand-written contour and the paper's part on a
/// wall with friction: the set `bench-laws` runs when given none (relative to the project's
/// root). `fig08_friction_uncompensated` is left out: it switches the friction-aware normal
/// off to show what friction does, and every law then rebuilds the wall 0.3 mm off, which
/// says nothing about the law.
pub const DEFAULT_SET: [&str; 3] = [
    "scenarios/fig08_path.toml",
    "scenarios/user_contour_example.toml",
    "scenarios/fig08_friction.toml",
];

/// `bench-laws`' arguments.
#[derive(Debug, clap::Args)]
pub struct BenchLawsArgs {
    /// Scenario files. Default: fig08_path both ways round, user_contour_example and
    /// fig08_friction.
    scenarios: Vec<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "runs/bench-laws")]
    out: PathBuf,
    /// Worker threads. Default: the available cores.
    #[arg(long)]
    jobs: Option<usize>,
    /// Largest force RMS error a cell may have, N.
    #[arg(long, value_name = "N", default_value_t = Constraints::default().max_force_rms_n)]
    max_force_rms_n: f64,
    /// Largest |e| a cell may have, N.
    #[arg(long, value_name = "N", default_value_t = Constraints::default().max_abs_error_n)]
    max_abs_error_n: f64,
    /// Largest path error away from sharp corners a cell may have, mm.
    #[arg(long, value_name = "MM", default_value_t = Constraints::default().max_path_away_mm)]
    max_path_away_mm: f64,
    /// A tuned law to run beside the hand defaults: a scenario fragment as `tune` writes it
    /// (`best.toml`, `tunings/tuned/*.toml`); its feed is the bench's. Repeat for several.
    #[arg(long, value_name = "FRAGMENT")]
    tuned: Vec<PathBuf>,
    /// Also climb the delay axis: each law at 10 mm/s with its commands 0, 5, … 100 ms late
    /// until it fails the constraints (its delay margin), and each law on the paper's arm
    /// (`drive.preset = "scorbot_er7_pc"`).
    #[arg(long)]
    delays: bool,
}

/// The scenarios the bench runs: the files given, or the default set with fig08_path also
/// run clockwise (`fig08_path_cw`).
fn bench_set(files: &[PathBuf]) -> Result<Vec<Scenario>, String> {
    let load = |path: &Path| Scenario::load(path).map_err(|e| e.to_string());
    if !files.is_empty() {
        return files.iter().map(|f| load(f)).collect();
    }
    let mut set = Vec::new();
    for file in DEFAULT_SET {
        let path = Path::new(file);
        if !path.is_file() {
            return Err(format!(
                "{file}: not found in {}; name the scenario files, or run from the project's root",
                std::path::absolute(".").unwrap_or_default().display()
            ));
        }
        let scenario = load(path)?;
        if file.ends_with("fig08_path.toml") {
            let mut spec = scenario.spec.clone();
            spec.name = format!("{}_cw", spec.name);
            spec.controller.direction = crate::scenario::DirectionSpec::Clockwise;
            set.push(scenario);
            set.push(Scenario::from_spec(path, spec).map_err(|e| e.to_string())?);
        } else {
            set.push(scenario);
        }
    }
    Ok(set)
}

/// Runs `bench-laws` on `--jobs` threads (default `cores`): prints each law's highest feed and
/// writes the report.
pub fn bench_laws(args: &BenchLawsArgs, cores: usize) -> Result<(), String> {
    let workers = args.jobs.unwrap_or(cores);
    let constraints = Constraints {
        max_force_rms_n: positive("--max-force-rms-n", args.max_force_rms_n)?,
        max_abs_error_n: positive("--max-abs-error-n", args.max_abs_error_n)?,
        max_path_away_mm: positive("--max-path-away-mm", args.max_path_away_mm)?,
        max_contact_losses: 0,
    };
    let set = bench_set(&args.scenarios)?;
    let mut entrants: Vec<Entrant> = LAWS.iter().map(|&law| Entrant::default_of(law)).collect();
    for fragment in &args.tuned {
        let entrant = Entrant::tuned(fragment).map_err(|e| e.to_string())?;
        // A key the scenarios refuse is the fragment's to mend, said once, not in every cell.
        if let Some(first) = set.first() {
            variant(first, &entrant, FEEDS_MM_S[0])
                .map_err(|e| format!("{}: {e}", fragment.display()))?;
        }
        entrants.push(entrant);
    }
    let mut report = bench(&set, &entrants, constraints, workers);
    if args.delays {
        report.delay = Some(delay_axis(&set, &entrants, constraints, workers));
    }
    let files = write(&args.out, &report).map_err(|e| e.to_string())?;
    for law in &report.laws {
        let feed = law
            .highest_feed_mm_s
            .map_or("none".to_owned(), |f| format!("{f} mm/s"));
        outln!(
            "{:<11} highest feed meeting the constraints: {feed}",
            law.law
        );
    }
    if let Some(delay) = &report.delay {
        for law in &delay.laws {
            let margin = law
                .margin_ms
                .map_or("none".to_owned(), |d| format!("{d} ms"));
            let preset = if law.meets_on_preset {
                "meets"
            } else {
                "fails"
            };
            outln!(
                "{:<11} at {} mm/s: delay margin {margin}; on the {} arm it {preset} the constraints",
                law.law,
                delay.feed_mm_s,
                delay.preset
            );
        }
    }
    outln!("  outputs in {}:", args.out.display());
    for file in files {
        let name = file
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        outln!("    {name}");
    }
    Ok(())
}

fn positive(flag: &str, value: f64) -> Result<f64, String> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(format!("{flag} {value}: must be a finite number > 0"))
    }
}

//! `scorbot-sim sweep …`: plan a sweep, run one variant (what a cluster engine launches), run
//! them all locally on every core, say where a sweep stands, and report it.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};

use indicatif::{ProgressBar, ProgressStyle};

use super::stdout::{out, outln};
use super::{EXIT_BAD_INPUT, EXIT_NOTHING_FOUND, EXIT_RUN_FAILED, bad_input};
use crate::lockstep;
use crate::parallel;
use crate::replay::ControllerSource;
use crate::sweep::{self, SweepDir, SweepSpec, array_syntax};

/// The environment variables cluster engines pass an array task's index in, in the order
/// they are tried: Slurm, HyperQueue, PBS.
const INDEX_VARIABLES: [&str; 3] = ["SLURM_ARRAY_TASK_ID", "HQ_TASK_ID", "PBS_ARRAY_INDEX"];

/// What a `sweep` subcommand does.
#[derive(Debug, clap::Subcommand)]
pub enum SweepCommand {
    /// Expand a sweep file into DIR: manifest.jsonl, one scenario per variant, sweep.json,
    /// slurm.sbatch and hq-job.toml.
    Plan {
        /// The sweep file (TOML).
        sweep: PathBuf,
        /// The sweep folder to create.
        #[arg(long)]
        out: PathBuf,
    },
    /// Run one variant into DIR/results/<index>.json (skipped when done). The index comes
    /// from --index, else SLURM_ARRAY_TASK_ID, HQ_TASK_ID or PBS_ARRAY_INDEX.
    RunOne {
        /// The sweep folder.
        dir: PathBuf,
        /// The variant.
        #[arg(long)]
        index: Option<usize>,
        /// Run the variant again if its run could not be made before (also when the
        /// environment sets SCORBOT_SIM_RETRY_FAILED=1, as a job array's resubmission does).
        #[arg(long)]
        retry_failed: bool,
    },
    /// Run every variant not done yet on this machine's cores, up to --batch of them at a
    /// time in one rapier world on each (each result as it is alone, bit for bit); stop it
    /// and run it again, and it carries on.
    Run {
        /// The sweep folder.
        dir: PathBuf,
        /// Worker threads. Default: the available cores.
        #[arg(long)]
        jobs: Option<usize>,
        /// Variants stepped together in one rapier world per worker, 1 to 3 (1: each in a
        /// world of its own, as run-one runs it).
        #[arg(long, default_value_t = lockstep::MAX_BATCH, value_parser = batch_size)]
        batch: usize,
        /// Also run again every variant whose run could not be made before.
        #[arg(long)]
        retry_failed: bool,
    },
    /// Print how many variants are done (passed or not), could not run and are missing, with
    /// the indices that could not run and the missing ones in array syntax for
    /// `sbatch --array=` / `hq submit --array=`.
    Status {
        /// The sweep folder.
        dir: PathBuf,
    },
    /// Write report.json, report.md, histograms.png and sensitivity.png and print the table.
    Report {
        /// The sweep folder.
        dir: PathBuf,
    },
    /// Print one Markdown table of several sweeps side by side (the same variants on other
    /// settings, say): pass rate with its 95 % interval, path away and force RMS at p50 and
    /// p95. Writes nothing.
    Compare {
        /// The sweep folders, in the table's order.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
    },
}

/// Runs a `sweep` subcommand, its variants with the controllers `source` makes.
pub fn sweep(
    command: SweepCommand,
    jobs_default: usize,
    source: &dyn ControllerSource,
) -> ExitCode {
    let exe = std::env::current_exe().unwrap_or_else(|_| PathBuf::from("scorbot-sim"));
    match command {
        SweepCommand::Plan { sweep, out } => plan(&sweep, &out, &exe),
        SweepCommand::RunOne {
            dir,
            index,
            retry_failed,
        } => run_one(
            &dir,
            index,
            retry_failed || retry_from_environment(),
            source,
        ),
        SweepCommand::Run {
            dir,
            jobs,
            batch,
            retry_failed,
        } => run(
            &dir,
            jobs.unwrap_or(jobs_default),
            batch,
            retry_failed,
            source,
        ),
        SweepCommand::Status { dir } => status(&dir),
        SweepCommand::Report { dir } => report(&dir, &exe),
        SweepCommand::Compare { dirs } => compare(&dirs, &exe),
    }
}

fn plan(path: &Path, out: &Path, exe: &Path) -> ExitCode {
    let spec = match SweepSpec::load(path) {
        Ok(spec) => spec,
        Err(error) => return bad_input(&error),
    };
    match sweep::plan(&spec, path, out, exe) {
        Ok(variants) => {
            outln!(
                "sweep {}: {} variants planned into {}\n  run here:   scorbot-sim sweep run {}\n  on Slurm:   sbatch {}\n  on HQ:      hq job submit-file {}",
                spec.name,
                variants.len(),
                out.display(),
                out.display(),
                out.join("slurm.sbatch").display(),
                out.join("hq-job.toml").display(),
            );
            ExitCode::SUCCESS
        }
        Err(error) => bad_input(&error),
    }
}

fn open(dir: &Path) -> Result<SweepDir, ExitCode> {
    SweepDir::open(dir).map_err(|error| bad_input(&error))
}

/// The environment variable that asks `run-one` to run a variant that could not run again:
/// what a job array's resubmission of those variants sets (`sbatch --export=ALL,…=1`).
const RETRY_VARIABLE: &str = "SCORBOT_SIM_RETRY_FAILED";

/// Whether the environment asks for failed variants to run again ([`RETRY_VARIABLE`] = 1).
fn retry_from_environment() -> bool {
    std::env::var(RETRY_VARIABLE).is_ok_and(|value| value.trim() == "1")
}

fn run_one(
    dir: &Path,
    index: Option<usize>,
    retry_failed: bool,
    source: &dyn ControllerSource,
) -> ExitCode {
    let index = match index.map(Ok).or_else(index_from_environment) {
        Some(Ok(index)) => index,
        Some(Err(message)) => return bad_input(&message),
        None => {
            return bad_input(&format!(
                "{}: no variant index: give --index or set one of {}",
                dir.display(),
                INDEX_VARIABLES.join(", ")
            ));
        }
    };
    let sweep = match SweepDir::open_for_one(dir) {
        Ok(sweep) => sweep,
        Err(error) => return bad_input(&error),
    };
    match sweep.run_one(index, source, retry_failed) {
        Ok((result, ran)) => {
            outln!(
                "variant {index}: {}{}",
                if result.error.is_some() {
                    "could not run"
                } else if result.pass {
                    "passed"
                } else {
                    "did not pass"
                },
                if ran { "" } else { " (already done)" }
            );
            if result.error.is_some() {
                ExitCode::from(EXIT_RUN_FAILED)
            } else {
                ExitCode::SUCCESS
            }
        }
        Err(error) => bad_input(&error),
    }
}

/// A `--batch` value: 1 to [`lockstep::MAX_BATCH`].
fn batch_size(text: &str) -> Result<usize, String> {
    match text.parse::<usize>() {
        Ok(size) if (1..=lockstep::MAX_BATCH).contains(&size) => Ok(size),
        _ => Err(format!(
            "{text:?} is not a batch size from 1 to {}",
            lockstep::MAX_BATCH
        )),
    }
}

/// The index an engine set, or why the variable holds no index.
fn index_from_environment() -> Option<Result<usize, String>> {
    INDEX_VARIABLES.iter().find_map(|name| {
        let value = std::env::var(name).ok()?;
        Some(
            value
                .trim()
                .parse()
                .map_err(|_| format!("{name}={value:?} is not a variant index")),
        )
    })
}

fn run(
    dir: &Path,
    jobs: usize,
    batch: usize,
    retry_failed: bool,
    source: &dyn ControllerSource,
) -> ExitCode {
    let sweep = match open(dir) {
        Ok(sweep) => sweep,
        Err(code) => return code,
    };
    let state = sweep.status();
    let mut todo = state.missing;
    if retry_failed {
        todo.extend(state.failed);
        todo.sort_unstable();
    }
    let already = sweep.variants.len() - todo.len();
    let progress = ProgressBar::new(sweep.variants.len() as u64);
    progress.set_style(
        ProgressStyle::with_template(
            "{bar:40} {pos}/{len} variants, {elapsed} elapsed, ETA {eta}  {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    progress.set_position(already as u64);
    let (passed, failed) = (AtomicUsize::new(0), AtomicUsize::new(0));
    // One share of the variants per worker, each share stepped `batch` at a time in its
    // worker's world, results kept as each variant ends.
    let workers = jobs.clamp(1, todo.len().max(1));
    let shares: Vec<&[usize]> = todo.chunks(todo.len().div_ceil(workers).max(1)).collect();
    let errors = parallel::map(&shares, workers, |share| {
        let mut first_error = None;
        sweep.run_batch(share, source, batch, retry_failed, |_, outcome| {
            match &outcome {
                Ok((result, _)) if result.pass => {
                    passed.fetch_add(1, Ordering::Relaxed);
                }
                _ => {
                    failed.fetch_add(1, Ordering::Relaxed);
                }
            }
            progress.set_message(format!(
                "this run: {} passed, {} not",
                passed.load(Ordering::Relaxed),
                failed.load(Ordering::Relaxed)
            ));
            progress.inc(1);
            if let Err(error) = outcome {
                first_error.get_or_insert(error.to_string());
            }
        });
        first_error
    });
    progress.finish();
    if let Some(error) = errors.into_iter().flatten().next() {
        eprintln!("scorbot-sim: {error}");
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    status(dir)
}

fn status(dir: &Path) -> ExitCode {
    let sweep = match open(dir) {
        Ok(sweep) => sweep,
        Err(code) => return code,
    };
    let status = sweep.status();
    outln!(
        "sweep {}: {} variants; done {} (passed {}, did not pass {}), could not run {}, missing {}",
        sweep.sweep.name,
        sweep.variants.len(),
        status.done,
        status.passed,
        status.done - status.passed,
        status.failed.len(),
        status.missing.len()
    );
    if !status.failed.is_empty() {
        outln!("  could not run: {}", array_syntax(&status.failed));
    }
    if !status.missing.is_empty() {
        outln!("  missing: {}", array_syntax(&status.missing));
    }
    if !status.missing.is_empty() {
        outln!(
            "  resubmit: sbatch --array={} {}",
            array_syntax(&status.missing),
            dir.join("slurm.sbatch").display()
        );
    }
    if !status.failed.is_empty() {
        outln!(
            "  run again what could not run: scorbot-sim sweep run {} --retry-failed, or sbatch --array={} --export=ALL,{RETRY_VARIABLE}=1 {}",
            dir.display(),
            array_syntax(&status.failed),
            dir.join("slurm.sbatch").display()
        );
    }
    if status.failed.is_empty() && status.missing.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(EXIT_RUN_FAILED)
    }
}

fn compare(dirs: &[PathBuf], exe: &Path) -> ExitCode {
    let mut reports = Vec::with_capacity(dirs.len());
    for dir in dirs {
        let sweep = match open(dir) {
            Ok(sweep) => sweep,
            Err(code) => return code,
        };
        let results = sweep.results();
        reports.push(sweep::report::build(&sweep, &results, exe));
    }
    out!("{}", sweep::report::comparison(&reports));
    ExitCode::SUCCESS
}

fn report(dir: &Path, exe: &Path) -> ExitCode {
    let sweep = match open(dir) {
        Ok(sweep) => sweep,
        Err(code) => return code,
    };
    let results = sweep.results();
    let report = sweep::report::build(&sweep, &results, exe);
    match sweep::report::write(&sweep, &results, &report) {
        Ok(files) => {
            out!("{}", sweep::report::table(&report));
            for file in files {
                outln!("  {}", file.display());
            }
            if report.empty {
                return ExitCode::from(EXIT_NOTHING_FOUND);
            }
            ExitCode::SUCCESS
        }
        Err(error) => bad_input(&error),
    }
}

//! `scorbot-sim tune`: tune a law's parameters ([`crate::tune`]) from the command line: the
//! arguments, a line a generation, where the files went.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use super::stdout::{out, outln};
use super::{EXIT_RUN_FAILED, bad_input};
use crate::replay::ControllerSource;
use crate::tune::{GenerationRecord, Runner, TuneEnd, tune as run_tuning};

/// `tune`'s arguments.
#[derive(Debug, clap::Args)]
pub struct TuneArgs {
    /// The tuning file (TOML).
    tuning: PathBuf,
    /// Output folder (default runs/tune/<name>); run `tune` again with the same folder and
    /// it carries on where it stopped.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads. Default: the available cores.
    #[arg(long)]
    jobs: Option<usize>,
    /// Run nothing here: plan the first generation (or the judging) not yet run and stop, for
    /// a cluster engine to run its folder (`sbatch DIR/slurm.sbatch`, `hq job submit-file
    /// DIR/hq-job.toml`); run `tune` again once it has.
    #[arg(long)]
    plan_only: bool,
}

/// Runs `tune` with the controllers `source` makes: exit 0 when the best candidate kept the
/// constraints on every training scenario, 1 when none did, 2 on bad input or a sweep folder
/// that cannot be read or written, and 0 with the folder to run when `--plan-only` stopped
/// for a cluster.
pub fn tune(args: &TuneArgs, cores: usize, source: &dyn ControllerSource) -> ExitCode {
    let out = match &args.out {
        Some(out) => out.clone(),
        None => match crate::tune::spec::TuningSpec::load(&args.tuning) {
            Ok(spec) => Path::new("runs").join("tune").join(spec.name),
            Err(error) => return bad_input(&error),
        },
    };
    let runner = if args.plan_only {
        Runner::Elsewhere
    } else {
        Runner::Here(args.jobs.unwrap_or(cores))
    };
    let exe = std::env::current_exe().unwrap_or_else(|_| PathBuf::from("scorbot-sim"));
    let mut progress = |record: &GenerationRecord| {
        let best = &record.scores[record.best()];
        let feasible = record.scores.iter().filter(|s| s.feasible).count();
        outln!(
            "generation {:>3}: {feasible}/{} feasible; best merit {:.6}{}",
            record.generation,
            record.scores.len(),
            best.merit,
            record.candidates[record.best()]
                .values
                .iter()
                .map(|(k, v)| format!(", {k} = {v:.6}"))
                .collect::<String>()
        );
    };
    match run_tuning(&args.tuning, &out, runner, &exe, source, &mut progress) {
        Ok(TuneEnd::Waiting { dir, missing }) => {
            outln!(
                "planned {} ({missing} variants to run): run it with `scorbot-sim sweep run {}`, `sbatch {}` or `hq job submit-file {}`, then run this `tune` again",
                dir.display(),
                dir.display(),
                dir.join("slurm.sbatch").display(),
                dir.join("hq-job.toml").display()
            );
            ExitCode::SUCCESS
        }
        Ok(TuneEnd::Finished(report, files)) => {
            out!("{}", crate::tune::report::table(&report));
            outln!("  outputs in {}:", out.display());
            for file in files {
                outln!("    {}", file.display());
            }
            if report.best.as_ref().is_some_and(|b| b.score.feasible) {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(EXIT_RUN_FAILED)
            }
        }
        Err(error) => bad_input(&error),
    }
}

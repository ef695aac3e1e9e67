//! `scorbot-sim identify`: fit a cell's scenario keys to its recorded traces
//! ([`crate::identify`]) from the command line: the arguments, a line a step, where the
//! files went.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use super::bad_input;
use super::stdout::{out, outln};
use crate::identify::{Progress, identify as run_identification, report, spec::IdentificationSpec};

/// `identify`'s arguments.
#[derive(Debug, clap::Args)]
pub struct IdentifyArgs {
    /// The identification file (TOML).
    identification: PathBuf,
    /// Output folder (default runs/identify/<name>); run `identify` again with the same
    /// folder and it carries on where it stopped.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads. Default: the available cores.
    #[arg(long)]
    jobs: Option<usize>,
}

/// Runs `identify`: exit 0 with the fit made (flags and all: they are findings, not
/// failures), 2 on bad input or a folder that cannot be written.
pub fn identify(args: &IdentifyArgs, cores: usize) -> ExitCode {
    let out = match &args.out {
        Some(out) => out.clone(),
        None => match IdentificationSpec::load(&args.identification) {
            Ok(spec) => Path::new("runs").join("identify").join(spec.name),
            Err(error) => return bad_input(&error),
        },
    };
    let mut progress = |step: &Progress| match step {
        Progress::Delay { lag_s, window_ms } => outln!(
            "command latency by cross-correlation: {:.2} ms; searched within [{:.2}, {:.2}] ms",
            lag_s * 1e3,
            window_ms[0],
            window_ms[1]
        ),
        Progress::Generation { index, best } => {
            outln!("generation {index:>3}: best discrepancy {best:.6}")
        }
        Progress::Refined { cost } => {
            outln!("Levenberg–Marquardt: discrepancy {cost:.6}")
        }
    };
    match run_identification(
        &args.identification,
        &out,
        args.jobs.unwrap_or(cores),
        &mut progress,
    ) {
        Ok((found, files)) => {
            out!("{}", report::table(&found));
            outln!("  outputs in {}:", out.display());
            for file in files {
                outln!("    {}", file.display());
            }
            ExitCode::SUCCESS
        }
        Err(error) => bad_input(&error),
    }
}

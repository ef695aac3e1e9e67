//! The `scorbot-sim` command line: argument parsing and wiring only.

mod curve;
mod run;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::controller::{FuzzySets, FuzzyStepLaw, StepLaw, TrackingConfig};
use crate::scenario::Scenario;
use curve::CurveFormat;

const EXAMPLES: &str = "\
Examples:
  scorbot-sim run scenarios/fig08_path.toml
  scorbot-sim controller-curve --format json > curve.json
  scorbot-sim controller-curve --scenario scenarios/fig08_path.toml

Exit codes: 0 success, 1 the run ended in a safety stop or did not meet its goal,
2 bad input (the message names the file and the key or line).";

/// Force-controlled contour tracking with a simulated SCORBOT-ER VII.
#[derive(Debug, Parser)]
#[command(name = "scorbot-sim", version, about, after_help = EXAMPLES)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one scenario and print its metrics against the exact contour.
    Run {
        /// The scenario file (TOML).
        scenario: PathBuf,
    },
    /// Print the normal step law's transfer curve, e(k) in N → Δx in m, and its fuzzy sets.
    ControllerCurve {
        /// Use this scenario's controller settings instead of the defaults.
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// Output format.
        #[arg(long, value_enum, default_value_t = CurveFormat::Csv)]
        format: CurveFormat,
    },
}

/// Exit code for a run that ended in a safety stop or missed its goal.
const EXIT_RUN_FAILED: u8 = 1;
/// Exit code for bad input.
const EXIT_BAD_INPUT: u8 = 2;

/// Parses the arguments, runs the command and returns the process exit code.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Run { scenario } => match Scenario::load(&scenario) {
            Ok(scenario) => match run::run(&scenario) {
                Ok(true) => ExitCode::SUCCESS,
                Ok(false) => ExitCode::from(EXIT_RUN_FAILED),
                Err(error) => bad_input(&format!("{}: {error}", scenario.path.display())),
            },
            Err(error) => bad_input(&error),
        },
        Command::ControllerCurve { scenario, format } => {
            let (law, setpoint_n) = match scenario {
                Some(path) => match Scenario::load(&path) {
                    Ok(s) => (
                        s.controller.step_law().clone(),
                        s.controller.config().setpoint_n,
                    ),
                    Err(error) => return bad_input(&error),
                },
                None => match FuzzyStepLaw::new(FuzzySets::default()) {
                    Ok(law) => (StepLaw::Fuzzy(law), TrackingConfig::default().setpoint_n),
                    Err(error) => return bad_input(&error),
                },
            };
            let mut out = std::io::stdout().lock();
            match curve::write_curve(&law, setpoint_n, format, &mut out) {
                Ok(()) => ExitCode::SUCCESS,
                Err(error) if error.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
                Err(error) => {
                    eprintln!("scorbot-sim: cannot write the curve: {error}");
                    ExitCode::from(EXIT_RUN_FAILED)
                }
            }
        }
    }
}

fn bad_input(error: &dyn std::fmt::Display) -> ExitCode {
    eprintln!("scorbot-sim: {error}");
    ExitCode::from(EXIT_BAD_INPUT)
}

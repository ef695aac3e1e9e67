//! The `scorbot-sim` command line: argument parsing and wiring only.

mod bench_laws;
mod check;
mod curve;
mod drive_effects;
mod equivalence;
mod identify;
mod link;
pub mod outputs;
mod qualify;
mod run;
mod score;
mod stdout;
mod suite;
mod sweep;
mod tune;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::controller::{FuzzySets, FuzzyStepLaw, StepLaw, TrackingConfig};
use crate::replay::{BuiltIn, ControllerSource};
use crate::scenario::Scenario;
use curve::CurveFormat;
use outputs::Viewer;
use suite::SuiteOutcome;

const EXAMPLES: &str = "\
Examples:
  scorbot-sim run scenarios/fig08_path.toml
  scorbot-sim run scenarios/fig07_fuzzy_vs_constant.toml --out /tmp/fig07 --seed 3
  scorbot-sim run scenarios/fig08_path.toml --spawn
  scorbot-sim suite
  scorbot-sim check
  scorbot-sim check --update scenarios/fig08_path.toml
  scorbot-sim score runs/fig08_path/trace.csv --scenario scenarios/fig08_path.toml
  rerun runs/fig08_path/recording.rrd
  scorbot-sim controller-curve --format json > curve.json
  scorbot-sim controller-curve --scenario scenarios/fig08_path.toml
  scorbot-sim serve scenarios/fig08_path.toml --listen 127.0.0.1:7000 --pace 10
  scorbot-sim control scenarios/fig08_path.toml --connect 127.0.0.1:7000
  scorbot-sim sweep plan sweeps/fig08_robustness.toml --out runs/sweep
  scorbot-sim sweep run runs/sweep && scorbot-sim sweep report runs/sweep
  scorbot-sim tune tunings/pi_fig08_30.toml

Exit codes: 0 success, 1 the run ended in a safety stop or did not meet its goal,
2 bad input (the message names the file and the key or line), 3 nothing found to do
(no scenario where it looked, no finished sweep variant to report); docs/exit-codes.md
lists each command's.";

/// Force-controlled contour tracking with a simulated SCORBOT-ER VII.
#[derive(Debug, Parser)]
#[command(name = "scorbot-sim", version, about, after_help = EXAMPLES)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one scenario: write trace.csv, metrics.json, its figures (PNG) and
    /// recording.rrd into the output folder, and print its metrics.
    Run {
        /// The scenario file (TOML).
        scenario: PathBuf,
        /// Output folder. Default: runs/<scenario name>/.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Seed of the run's random streams, instead of the scenario's.
        #[arg(long)]
        seed: Option<u64>,
        #[command(flatten)]
        viewer: ViewerArgs,
    },
    /// Qualify the probe: trace the scenario's ring gauge ([qualification]) at two forces,
    /// fit the effective tool radius and the contact stiffness, write qualification.json
    /// (which `tool.qualification` reads) and print them.
    Qualify {
        /// The scenario file (TOML) with a [qualification] table.
        scenario: PathBuf,
        /// Output folder. Default: runs/<scenario name>_qualification/.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Score a trace recorded anywhere (run's own trace.csv, the robot side of a link, the
    /// real arm, another simulator) against a scenario's exact geometry: write what `run`
    /// writes and print its metrics.
    Score(score::ScoreArgs),
    /// Run every scenario of a folder in parallel, each into <out>/<scenario name>/, and print
    /// one table of results.
    Suite {
        /// The folder of scenario files.
        #[arg(default_value = "scenarios")]
        dir: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "runs")]
        out: PathBuf,
        /// Worker threads. Default: the available cores.
        #[arg(long)]
        jobs: Option<usize>,
        /// Do not write recording.rrd files.
        #[arg(long)]
        no_rrd: bool,
    },
    /// Replay scenarios and compare their contact force and key metrics with the committed
    /// baselines (exit 1 on a regression); with --update, rewrite the baselines instead.
    Check {
        /// Scenario files. Default: every scenarios/*.toml.
        scenarios: Vec<PathBuf>,
        /// Rewrite the baselines from today's replays.
        #[arg(long)]
        update: bool,
        /// The folder of baselines.
        #[arg(long, default_value = "baselines")]
        baselines: PathBuf,
        /// Where figures of regressions go.
        #[arg(long, default_value = "runs/check")]
        out: PathBuf,
        /// Worker threads. Default: the available cores.
        #[arg(long)]
        jobs: Option<usize>,
    },
    /// Run scenarios on the fast arm plant and on the reference (`arm = "chain"` against
    /// `arm = "multibody"`) and print one Markdown table row each (exit 1 if any is outside
    /// the equivalence bands).
    Equivalence {
        /// Scenario files. Default: every scenarios/*.toml.
        scenarios: Vec<PathBuf>,
    },
    /// The robot side of a link: serve the scenario's world on a UDP socket, a state each
    /// control period, applying the commands a `control` process sends; write serve.json
    /// and robot_trace.csv.
    Serve(link::ServeArgs),
    /// The controller side of a link: run the scenario's controller against a `serve`
    /// process; write what `run` writes (from what came over the wire) and link.json.
    Control(link::ControlArgs),
    /// Every normal law (fuzzy, constant, pi, admittance, curvature) on a set of scenarios at
    /// feeds 5 to 50 mm/s: report.md, report.json and plots, and each law's highest feed
    /// meeting the constraints.
    BenchLaws(bench_laws::BenchLawsArgs),
    /// The scenario's law on the ideal arm, with each effect of a real arm's `[drive]`
    /// preset alone (latency, servos, encoder counts, D/A steps, joint give, backlash) and
    /// with all of it: effects.md, effects.json and the table printed.
    DriveEffects(drive_effects::DriveEffectsArgs),
    /// Tune a law's parameters with CMA-ES, each generation run as a sweep on the training
    /// scenarios; judge the best against the hand defaults on held-out scenarios too:
    /// best.toml, report.md, report.json, convergence.png.
    Tune(tune::TuneArgs),
    /// Fit a cell's unknown scenario keys (stiffness, friction, probe radius, the part's
    /// placement, the sensor's bias and noise, the latency, the servos) to traces recorded
    /// on it, replaying their commands open loop: fitted.toml, report.md, report.json,
    /// fit.png.
    Identify(identify::IdentifyArgs),
    /// Robustness sweeps: plan, run (one variant, or all here), status, report.
    Sweep {
        #[command(subcommand)]
        command: sweep::SweepCommand,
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

/// Where `run` sends its recording.
#[derive(Debug, clap::Args)]
#[group(multiple = false)]
pub struct ViewerArgs {
    /// Spawn the rerun viewer and stream the run to it live (instead of recording.rrd).
    #[arg(long)]
    spawn: bool,
    /// Stream the run to a running rerun viewer at this URL (instead of recording.rrd),
    /// e.g. rerun+http://127.0.0.1:9876/proxy.
    #[arg(long, value_name = "URL")]
    connect: Option<String>,
    /// Write no recording at all.
    #[arg(long)]
    no_rrd: bool,
}

impl ViewerArgs {
    fn viewer(&self) -> Viewer {
        match (&self.connect, self.spawn, self.no_rrd) {
            (Some(url), _, _) => Viewer::Connect(url.clone()),
            (None, true, _) => Viewer::Spawn,
            (None, false, true) => Viewer::None,
            (None, false, false) => Viewer::File,
        }
    }
}

/// Exit code for a run that ended in a safety stop or missed its goal.
const EXIT_RUN_FAILED: u8 = 1;
/// Exit code for bad input.
const EXIT_BAD_INPUT: u8 = 2;
/// Exit code for a command that found nothing to do where it looked: no scenario in a
/// folder, no finished variant to report. Nothing is not success.
const EXIT_NOTHING_FOUND: u8 = 3;

/// Parses the arguments, runs the command with the scenarios' own controllers and returns
/// the process exit code.
pub fn main() -> ExitCode {
    main_with(&BuiltIn)
}

/// [`main`] with the controllers `source` makes in place of the scenarios' own, for `run`,
/// `suite`, `control` and `sweep run|run-one`: a user's program that implements
/// [`Controller`](crate::controller::Controller) for its own law gets the whole command line,
/// outputs and cluster sweeps included, by calling this from its `main`. `check`,
/// `equivalence`, `serve` and `controller-curve` keep the scenarios' own controllers (the
/// committed baselines, the plants' comparison and the robot side are theirs).
pub fn main_with(source: &dyn ControllerSource) -> ExitCode {
    report_panics_on_one_line();
    let cli = Cli::parse();
    match cli.command {
        Command::Run {
            scenario,
            out,
            seed,
            viewer,
        } => {
            let mut scenario = match Scenario::load(&scenario) {
                Ok(scenario) => scenario,
                Err(error) => return bad_input(&error),
            };
            if let Some(seed) = seed {
                scenario.spec.seed = seed;
            }
            let dir = out.unwrap_or_else(|| Path::new("runs").join(scenario.name()));
            match run::run(&scenario, source, &dir, &viewer.viewer()) {
                Ok(true) => ExitCode::SUCCESS,
                Ok(false) => ExitCode::from(EXIT_RUN_FAILED),
                Err(error) => bad_input(&error),
            }
        }
        Command::Qualify { scenario, out } => {
            let scenario = match Scenario::load(&scenario) {
                Ok(scenario) => scenario,
                Err(error) => return bad_input(&error),
            };
            let dir = out.unwrap_or_else(|| {
                Path::new("runs").join(format!("{}_qualification", scenario.name()))
            });
            match qualify::qualify(&scenario, &dir) {
                Ok(_) => ExitCode::SUCCESS,
                Err(error) if error.is_bad_input() => bad_input(&error),
                Err(error) => {
                    eprintln!("scorbot-sim: {error}");
                    ExitCode::from(EXIT_RUN_FAILED)
                }
            }
        }
        Command::Score(args) => {
            let scenario = match Scenario::load(&args.scenario) {
                Ok(scenario) => scenario,
                Err(error) => return bad_input(&error),
            };
            match score::score(&args, &scenario) {
                Ok(true) => ExitCode::SUCCESS,
                Ok(false) => ExitCode::from(EXIT_RUN_FAILED),
                Err(error) => bad_input(&error),
            }
        }
        Command::Suite {
            dir,
            out,
            jobs,
            no_rrd,
        } => {
            let jobs = jobs.unwrap_or_else(available_cores);
            let viewer = if no_rrd { Viewer::None } else { Viewer::File };
            match suite::suite(&dir, &out, &viewer, jobs, source) {
                Ok(SuiteOutcome::AllCompleted) => ExitCode::SUCCESS,
                Ok(SuiteOutcome::SomeFailed) => ExitCode::from(EXIT_RUN_FAILED),
                Ok(SuiteOutcome::SomeBadInput) => ExitCode::from(EXIT_BAD_INPUT),
                Ok(SuiteOutcome::NoScenarios) => nothing_found(&dir),
                Err(error) => cannot_list(&dir, &error, "give the folder: scorbot-sim suite DIR"),
            }
        }
        Command::Check {
            scenarios,
            update,
            baselines,
            out,
            jobs,
        } => {
            let scenarios = match scenarios_or_all(scenarios) {
                Ok(files) => files,
                Err(code) => return code,
            };
            let request = check::CheckRequest {
                scenarios,
                baselines,
                out,
                update,
                jobs: jobs.unwrap_or_else(available_cores),
            };
            match check::check(&request) {
                check::CheckOutcome::Passed => ExitCode::SUCCESS,
                check::CheckOutcome::Regressed => ExitCode::from(EXIT_RUN_FAILED),
                check::CheckOutcome::BadInput => ExitCode::from(EXIT_BAD_INPUT),
            }
        }
        Command::Equivalence { scenarios } => {
            let scenarios = match scenarios_or_all(scenarios) {
                Ok(files) => files,
                Err(code) => return code,
            };
            match equivalence::equivalence(&scenarios) {
                equivalence::EquivalenceOutcome::Equivalent => ExitCode::SUCCESS,
                equivalence::EquivalenceOutcome::Differs => ExitCode::from(EXIT_RUN_FAILED),
                equivalence::EquivalenceOutcome::BadInput => ExitCode::from(EXIT_BAD_INPUT),
            }
        }
        Command::Serve(args) => link::serve(&args),
        Command::Control(args) => link::control(&args, source),
        Command::Sweep { command } => sweep::sweep(command, available_cores(), source),
        Command::Tune(args) => tune::tune(&args, available_cores(), source),
        Command::Identify(args) => identify::identify(&args, available_cores()),
        Command::BenchLaws(args) => match bench_laws::bench_laws(&args, available_cores()) {
            Ok(()) => ExitCode::SUCCESS,
            Err(error) => bad_input(&error),
        },
        Command::DriveEffects(args) => {
            match drive_effects::drive_effects(&args, available_cores()) {
                Ok(()) => ExitCode::SUCCESS,
                Err(error) => bad_input(&error),
            }
        }
        Command::ControllerCurve { scenario, format } => {
            let (law, setpoint_n) = match scenario {
                Some(path) => match Scenario::load(&path) {
                    Ok(s) => match s.controller.law().step_law() {
                        Some(law) => (law.clone(), s.controller.config().setpoint_n),
                        None => {
                            return bad_input(&format!(
                                "{}: controller.law: the {} law has a state (its step depends on the errors before), so it has no curve of step against error; controller-curve draws the fuzzy and constant laws",
                                path.display(),
                                s.controller.law().name()
                            ));
                        }
                    },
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

/// `scenarios`, or every `scenarios/*.toml` when none is given (and none there is nothing
/// found).
fn scenarios_or_all(scenarios: Vec<PathBuf>) -> Result<Vec<PathBuf>, ExitCode> {
    if !scenarios.is_empty() {
        return Ok(scenarios);
    }
    let dir = Path::new("scenarios");
    match suite::scenario_files(dir) {
        Ok(files) if files.is_empty() => Err(nothing_found(dir)),
        Ok(files) => Ok(files),
        Err(error) => Err(cannot_list(
            dir,
            &error,
            "name the scenario files, or run from the project's root",
        )),
    }
}

/// Says that the scenario folder `dir` cannot be listed, where it was looked for and what to
/// do instead, and returns the bad-input exit code.
fn cannot_list(dir: &Path, error: &std::io::Error, instead: &str) -> ExitCode {
    let place = std::path::absolute(dir).unwrap_or_else(|_| dir.to_owned());
    bad_input(&format!(
        "{}: cannot list {}: {error}; {instead}",
        dir.display(),
        place.display()
    ))
}

/// Says that `dir` holds no scenario file, and returns the exit code for it.
fn nothing_found(dir: &Path) -> ExitCode {
    let place = std::path::absolute(dir).unwrap_or_else(|_| dir.to_owned());
    eprintln!(
        "scorbot-sim: {}: no scenario files (*.toml) in {}",
        dir.display(),
        place.display()
    );
    ExitCode::from(EXIT_NOTHING_FOUND)
}

fn available_cores() -> usize {
    std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
}

/// Has every panic print one line, `scorbot-sim: panic at FILE:LINE: MESSAGE`, instead of
/// the default two and a backtrace hint: the runner turns a controller's panic into the end
/// of its run, and its reason is what the user needs to read.
fn report_panics_on_one_line() {
    std::panic::set_hook(Box::new(|info| {
        let message = crate::runner::panic_message(info.payload());
        let place = info
            .location()
            .map_or_else(String::new, |l| format!(" at {}:{}", l.file(), l.line()));
        eprintln!("scorbot-sim: panic{place}: {message}");
    }));
}

fn bad_input(error: &dyn std::fmt::Display) -> ExitCode {
    eprintln!("scorbot-sim: {error}");
    ExitCode::from(EXIT_BAD_INPUT)
}

//! `scorbot-sim serve` and `scorbot-sim control`: the scenario's world and its controller in
//! two processes, across a UDP link (see [`crate::link`]).

use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

use super::outputs::{self, ReplayError, Viewer};
use super::stdout::{out, outln};
use super::{EXIT_RUN_FAILED, bad_input};
use crate::link::{
    self, DEFAULT_WATCHDOG_MIN_S, DEFAULT_WATCHDOG_PERIODS, Endpoint, FaultConfig, LinkReport,
    LinkRun, PROTOCOL_VERSION, Pacing, RigFactory, ServeOptions, ServeReport, ServedRig,
    ServedScenario, SessionRequest, Watchdog,
};
use crate::replay::{self, ControllerSource, LawRun};
use crate::report::RunCost;
use crate::robot::ArmModel;
use crate::runner;
use crate::scenario::{PlantKind, Scenario};
use crate::trace::csv::end_text;
use crate::world::WorldError;

/// Fault injection on what this side sends.
#[derive(Debug, Clone, clap::Args)]
pub struct FaultArgs {
    /// One-way delay of every datagram this side sends, ms of link (simulated) time.
    #[arg(long, value_name = "MS", default_value_t = 0.0)]
    link_latency_ms: f64,
    /// Extra delay drawn uniformly from 0 to this, ms of link time.
    #[arg(long, value_name = "MS", default_value_t = 0.0)]
    link_jitter_ms: f64,
    /// Fraction of the datagrams this side sends that are lost, 0–1.
    #[arg(long, value_name = "FRACTION", default_value_t = 0.0)]
    link_loss: f64,
    /// Fraction of the datagrams this side sends held back behind the next one, 0–1.
    #[arg(long, value_name = "FRACTION", default_value_t = 0.0)]
    link_reorder: f64,
    /// Seed of the fault stream. Default: the scenario's seed.
    #[arg(long, value_name = "SEED")]
    link_seed: Option<u64>,
}

impl FaultArgs {
    /// The faults, validated; `stream` tells the two sides' streams apart.
    fn faults(&self, scenario_seed: u64, stream: u64) -> Result<FaultConfig, String> {
        let faults = FaultConfig {
            latency_s: self.link_latency_ms * 1e-3,
            jitter_s: self.link_jitter_ms * 1e-3,
            loss: self.link_loss,
            reorder: self.link_reorder,
            seed: self
                .link_seed
                .unwrap_or(scenario_seed)
                .wrapping_mul(2)
                .wrapping_add(stream),
        };
        faults.validate().map_err(|e| e.to_string())?;
        Ok(faults)
    }
}

/// `serve`'s arguments.
#[derive(Debug, clap::Args)]
pub struct ServeArgs {
    /// The scenario file (TOML).
    scenario: PathBuf,
    /// Address to listen on, IP:PORT (port 0: any free port; the bound address is printed).
    #[arg(long, value_name = "ADDR")]
    listen: String,
    /// Pace the world at this many times real time (default 1: real time).
    #[arg(long, value_name = "N", conflicts_with = "lockstep")]
    pace: Option<f64>,
    /// Wait for the command answering each state (deterministic).
    #[arg(long)]
    lockstep: bool,
    /// Periods without a valid command after which the arm holds and the run stops.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_WATCHDOG_PERIODS)]
    watchdog_periods: u32,
    /// The least wall-clock time either watchdog waits, ms: at a high pace the periods are
    /// shorter than the operating system's scheduling hiccups.
    #[arg(long, value_name = "MS", default_value_t = DEFAULT_WATCHDOG_MIN_S * 1e3)]
    watchdog_min_ms: f64,
    /// Silence after which a state is sent again, in lockstep and for a session's first
    /// state, ms of wall clock (each silence counts as a missed period).
    #[arg(long, value_name = "MS", default_value_t = 200.0)]
    resend_ms: f64,
    /// How long to wait for each run's controller to say hello, s.
    #[arg(long, value_name = "S", default_value_t = 60.0)]
    hello_timeout_s: f64,
    /// Output folder for serve.json and robot_trace.csv. Default: runs/<scenario>/serve/.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Seed of the run's random streams, instead of the scenario's.
    #[arg(long)]
    seed: Option<u64>,
    #[command(flatten)]
    faults: FaultArgs,
}

/// `control`'s arguments.
#[derive(Debug, clap::Args)]
pub struct ControlArgs {
    /// The scenario file (TOML).
    scenario: PathBuf,
    /// The robot side's address, IP:PORT.
    #[arg(long, value_name = "ADDR")]
    connect: String,
    /// Periods without a fresh state after which the controller latches a safety stop.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_WATCHDOG_PERIODS)]
    watchdog_periods: u32,
    /// The least wall-clock time either watchdog waits, ms: at a high pace the periods are
    /// shorter than the operating system's scheduling hiccups.
    #[arg(long, value_name = "MS", default_value_t = DEFAULT_WATCHDOG_MIN_S * 1e3)]
    watchdog_min_ms: f64,
    /// How long to wait for the robot side's welcome, s.
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    connect_timeout_s: f64,
    /// Output folder. Default: runs/<scenario name>/.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Seed of the run's random streams, instead of the scenario's.
    #[arg(long)]
    seed: Option<u64>,
    /// Write no recording.
    #[arg(long)]
    no_rrd: bool,
    #[command(flatten)]
    faults: FaultArgs,
}

/// The fault streams of the two sides.
const ROBOT_STREAM: u64 = 0;
const CONTROLLER_STREAM: u64 = 1;

/// A scenario as the link serves it: the validated scenario (with `--seed` applied) and its
/// identity on the wire ([`link::scenario_identity`]).
struct LinkedScenario {
    scenario: Scenario,
    identity: u32,
}

fn load(path: &Path, seed: Option<u64>) -> Result<LinkedScenario, String> {
    let mut scenario = Scenario::load(path).map_err(|e| e.to_string())?;
    if let Some(seed) = seed {
        scenario.spec.seed = seed;
    }
    let bytes = std::fs::read(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let identity = link::scenario_identity(&bytes, scenario.spec.seed);
    Ok(LinkedScenario { scenario, identity })
}

fn address(flag: &str, text: &str) -> Result<SocketAddr, String> {
    text.parse()
        .map_err(|_| format!("{flag} {text}: not an address (want IP:PORT, e.g. 127.0.0.1:7000)"))
}

fn positive(flag: &str, value: f64, want: &str) -> Result<f64, String> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(format!("{flag} {value}: {want}"))
    }
}

/// The watchdog from `--watchdog-periods` and `--watchdog-min-ms`, each checked against its
/// range.
fn watchdog(periods: u32, min_ms: f64) -> Result<Watchdog, String> {
    if !(1..=1000).contains(&periods) {
        return Err(format!(
            "--watchdog-periods {periods}: must be from 1 to 1000"
        ));
    }
    if !(0.0..=60_000.0).contains(&min_ms) {
        return Err(format!(
            "--watchdog-min-ms {min_ms}: must be from 0 to 60000"
        ));
    }
    Ok(Watchdog {
        periods,
        min_s: min_ms * 1e-3,
    })
}

fn served(scenario: &Scenario, identity: u32) -> ServedScenario {
    ServedScenario {
        name: scenario.name().to_owned(),
        crc: identity,
        runs: scenario.controllers().len() as u32,
        period_s: scenario.period_s(),
    }
}

/// Builds each run's plant from the scenario.
struct Plants<'a>(&'a Scenario);

impl RigFactory for Plants<'_> {
    type Error = WorldError;

    fn build(&mut self, _run_index: u32) -> Result<Box<dyn ServedRig>, WorldError> {
        Ok(Box::new(replay::plant(self.0)?))
    }
}

/// Runs `serve`.
pub fn serve(args: &ServeArgs) -> ExitCode {
    let setup = || -> Result<_, String> {
        let LinkedScenario { scenario, identity } = load(&args.scenario, args.seed)?;
        let listen = address("--listen", &args.listen)?;
        let pacing = match (args.lockstep, args.pace) {
            (true, _) => Pacing::Lockstep,
            (false, pace) => Pacing::RealTime {
                pace: positive(
                    "--pace",
                    pace.unwrap_or(1.0),
                    "must be a positive factor of real time",
                )?,
            },
        };
        let options = ServeOptions {
            pacing,
            watchdog: watchdog(args.watchdog_periods, args.watchdog_min_ms)?,
            resend_s: positive("--resend-ms", args.resend_ms, "must be a positive time")? * 1e-3,
        };
        let hello_timeout = positive(
            "--hello-timeout-s",
            args.hello_timeout_s,
            "must be a positive time",
        )?;
        let faults = args.faults.faults(scenario.spec.seed, ROBOT_STREAM)?;
        let pace = match pacing {
            Pacing::RealTime { pace } => pace,
            Pacing::Lockstep => 1.0,
        };
        let socket =
            UdpSocket::bind(listen).map_err(|e| format!("--listen {listen}: cannot bind: {e}"))?;
        let endpoint =
            Endpoint::new(socket, faults, pace).map_err(|e| format!("--listen {listen}: {e}"))?;
        Ok((
            scenario,
            identity,
            options,
            Duration::from_secs_f64(hello_timeout),
            endpoint,
        ))
    };
    let (scenario, identity, options, hello_timeout, mut endpoint) = match setup() {
        Ok(setup) => setup,
        Err(message) => return bad_input(&message),
    };
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("runs").join(scenario.name()).join("serve"));
    if let Err(error) = crate::output::create_dir(&dir) {
        return bad_input(&error);
    }
    let bound = endpoint
        .local_addr()
        .map_or_else(|_| args.listen.clone(), |a| a.to_string());
    outln!("serving {} on {bound}", scenario.name());
    outln!(
        "  waiting up to {} s for each run's controller to say hello (--hello-timeout-s)",
        hello_timeout.as_secs_f64()
    );
    let served = served(&scenario, identity);
    let record = link::serve(
        &served,
        &mut Plants(&scenario),
        &mut endpoint,
        options,
        hello_timeout,
        |line| eprintln!("scorbot-sim serve: {line}"),
    );
    let record = match record {
        Ok(record) => record,
        Err(error) => {
            let key = match &error {
                WorldError::PathOutOfReach { .. } => "workpiece.origin_mm: ",
                WorldError::Urdf(_) | WorldError::RapierUrdf { .. } => "plant.urdf: ",
                _ => "",
            };
            return bad_input(&format!("{}: {key}{error}", scenario.path.display()));
        }
    };
    let pacing = match options.pacing {
        Pacing::Lockstep => "lockstep".to_owned(),
        Pacing::RealTime { pace } => format!("real time x{pace}"),
    };
    let report = ServeReport {
        scenario: scenario.name(),
        protocol_version: PROTOCOL_VERSION,
        listen: bound,
        pacing,
        watchdog_periods: options.watchdog.periods,
        completed: record.completed,
        end: &record.end,
        refused: &record.refused,
        sessions: record.sessions.iter().map(|s| s.summary()).collect(),
    };
    if let Err(error) = link::write_serve(&dir, &report, &record) {
        return bad_input(&error);
    }
    for session in &report.sessions {
        outln!(
            "  run {}: {} periods, {} commands applied, {} held; {}",
            session.run_index,
            session.periods,
            session.commands_applied,
            session.held_periods,
            session.end
        );
    }
    outln!("  {}", record.end);
    outln!(
        "  outputs in {}: serve.json, robot_trace.csv",
        dir.display()
    );
    if record.completed {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(EXIT_RUN_FAILED)
    }
}

/// Runs `control`.
pub fn control(args: &ControlArgs, source: &dyn ControllerSource) -> ExitCode {
    let setup = || -> Result<_, String> {
        let LinkedScenario { scenario, identity } = load(&args.scenario, args.seed)?;
        let controllers = source
            .controllers(&scenario)
            .map_err(|e| format!("{}: {e}", scenario.path.display()))?;
        let peer = address("--connect", &args.connect)?;
        let watchdog = watchdog(args.watchdog_periods, args.watchdog_min_ms)?;
        let timeout = positive(
            "--connect-timeout-s",
            args.connect_timeout_s,
            "must be a positive time",
        )?;
        let faults = args.faults.faults(scenario.spec.seed, CONTROLLER_STREAM)?;
        let any: SocketAddr = if peer.is_ipv4() {
            ([0, 0, 0, 0], 0).into()
        } else {
            (std::net::Ipv6Addr::UNSPECIFIED, 0).into()
        };
        let socket = UdpSocket::bind(any)
            .and_then(|socket| socket.connect(peer).map(|()| socket))
            .map_err(|e| format!("--connect {peer}: {e}"))?;
        let endpoint =
            Endpoint::new(socket, faults, 1.0).map_err(|e| format!("--connect {peer}: {e}"))?;
        Ok((
            scenario,
            identity,
            controllers,
            peer,
            watchdog,
            Duration::from_secs_f64(timeout),
            endpoint,
        ))
    };
    let (scenario, identity, controllers, peer, watchdog, timeout, mut endpoint) = match setup() {
        Ok(setup) => setup,
        Err(message) => return bad_input(&message),
    };
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("runs").join(scenario.name()));
    let viewer = if args.no_rrd {
        Viewer::None
    } else {
        Viewer::File
    };
    let progress = ProgressBar::new_spinner().with_style(
        ProgressStyle::with_template("{spinner} {prefix} {msg} [{elapsed}]")
            .unwrap_or_else(|_| ProgressStyle::default_spinner()),
    );
    progress.set_prefix(format!("{} over {peer}", scenario.name()));
    // The arm's links for the recording, from the joint angles on the wire.
    let model = match scenario.spec.plant.kind {
        PlantKind::Rapier => scenario.urdf.model().ok(),
        PlantKind::Ideal => None,
    };
    let mut link_runs = Vec::new();
    let run_count = controllers.len();
    let replayed = outputs::runs_into(&scenario, &dir, &viewer, &progress, |observer, _| {
        let mut runs = Vec::new();
        for (index, mut controller) in controllers.into_iter().enumerate() {
            let law = controller.name().to_owned();
            observer.start_run(index, &law);
            let request = SessionRequest {
                session: session_number(index),
                scenario: scenario.name().to_owned(),
                scenario_crc: identity,
                run_index: index as u32,
                period_s: controller.period_s(),
            };
            let mut arm = link::connect(&mut endpoint, peer, &request, watchdog, timeout)
                .map_err(|e| ReplayError::Link(format!("--connect {peer}: {e}")))?;
            let compensation = controller.friction_compensation();
            let started = Instant::now();
            let record = runner::run(
                controller.as_mut(),
                &mut arm,
                scenario.max_duration_s,
                |row, arm| {
                    let links = link_poses(model.as_ref(), arm.joint_angles_rad());
                    observer.period(row, &links);
                },
            );
            let physics_steps = arm.physics_steps();
            let last_phase = record.rows.last().map(|row| row.phase);
            arm.finish(record.end.completed(), &end_text(&record.end, last_phase));
            let run = replay::law_run(
                &scenario,
                law.clone(),
                compensation,
                record,
                Some(RunCost {
                    physics_steps,
                    wall_time_s: started.elapsed().as_secs_f64(),
                }),
            );
            link_runs.push(LinkRun {
                controller: law,
                end: run
                    .metrics
                    .stop_reason
                    .clone()
                    .unwrap_or_else(|| "completed".to_owned()),
                periods: run.metrics.control_periods as u64,
                link: std::mem::take(endpoint.stats_mut()),
            });
            let stopped = !run.metrics.completed;
            runs.push(run);
            if stopped {
                break;
            }
        }
        Ok(runs)
    });
    progress.finish_and_clear();
    let mut replayed = match replayed {
        Ok(replayed) => replayed,
        Err(error) => return bad_input(&error),
    };
    let link_path = dir.join("link.json");
    let report = LinkReport {
        scenario: scenario.name(),
        protocol_version: PROTOCOL_VERSION,
        connect: peer.to_string(),
        watchdog_periods: watchdog.periods,
        runs: &link_runs,
    };
    if let Err(error) = link::write_link(&link_path, &report) {
        return bad_input(&error);
    }
    replayed.files.push(link_path);
    print_control(&scenario, &replayed.runs, &link_runs, &replayed.files, &dir);
    let completed = replayed.runs.len() == run_count
        && replayed.runs.iter().all(|r: &LawRun| r.metrics.completed);
    if completed {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(EXIT_RUN_FAILED)
    }
}

fn print_control(
    scenario: &Scenario,
    runs: &[LawRun],
    link_runs: &[LinkRun],
    files: &[PathBuf],
    dir: &Path,
) {
    for (run, link_run) in runs.iter().zip(link_runs) {
        out!("{}", super::run::summary(scenario, run));
        let stats = &link_run.link;
        outln!(
            "  link              {} sent ({} resent, {} lost and {} reordered by injection), {} received, {} accepted, {} dropped, {} superseded",
            stats.sent,
            stats.resent,
            stats.injected_losses,
            stats.injected_reorders,
            stats.received,
            stats.accepted,
            stats.dropped.total(),
            stats.superseded
        );
    }
    outln!("  outputs in {}:", dir.display());
    for file in files {
        let name = file.file_name().map_or_else(
            || file.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        outln!("    {name}");
    }
}

/// A session number unlikely to repeat across processes: the process id, the clock and the
/// run.
fn session_number(run_index: usize) -> u64 {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64);
    (u64::from(std::process::id()) << 32) ^ nanos ^ (run_index as u64)
}

/// The arm's link poses (base frame) at the joint angles the robot side sent.
fn link_poses(
    model: Option<&ArmModel>,
    joint_angles: Option<[f64; 5]>,
) -> Vec<(&str, nalgebra::Isometry3<f64>)> {
    match (model, joint_angles) {
        (Some(model), Some(q)) => model
            .link_poses(&q)
            .iter()
            .map(|l| (l.name, l.pose))
            .collect(),
        _ => Vec::new(),
    }
}

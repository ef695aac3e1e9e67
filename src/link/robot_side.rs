//! The robot side of the link (`serve`): the simulated plant behind a socket. Each control
//! period it reads the plant, sends the state, and applies the command that answers it; when
//! no valid command comes for `watchdog.periods` periods it holds the arm and stops, as a
//! real arm's external-control interface does.
//!
//! Pacing: in lockstep the plant waits for the command answering each state (the state is
//! sent again every `resend_s` of silence, and each silence counts as a missed period). At
//! real time (`pace` times it) period k ends at a wall-clock deadline; the freshest valid
//! command received by then is applied, or the arm holds for the period. The first state of
//! a session is always waited for in lockstep, so a session's start (building the world,
//! the handshake) costs no periods.
//!
//! A period without a valid command is a hold: the arm is brought to rest (the first such
//! period repeats the last displacement, each further one moves [`HOLD_DECAY`] of the
//! previous one's); once the watchdog expires it is not moved again.
//!
//! A command is valid when it is of this session, new (its sequence number above every one
//! seen), answers a state already sent and newer than the one the last applied command
//! answered, at most `watchdog.periods` old, spread over the control period, and no faster
//! than [`MAX_SPEED_M_S`].

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use nalgebra::{Point3, Vector3};
use serde::Serialize;

use super::endpoint::{Endpoint, Incoming};
use super::protocol::{
    Bye, Command, Hello, Message, Pacing, RobotStatus, SimTruth, State, Welcome, one_line_text,
};
use super::stats::LinkStats;
use super::watchdog::Watchdog;
use crate::controller::{CartesianCommand, HardwareInterface};
use crate::plant::{SpringWallPlant, Wall};
use crate::replay::ScenarioPlant;
use crate::runner::GroundTruth;
use crate::world::World;

/// The fastest tool-centre motion the robot side accepts, m/s: the SCORBOT-ER VII's
/// maximum path speed.
pub const MAX_SPEED_M_S: f64 = 1.0;

/// The first period without a valid command repeats the last displacement; each further
/// one moves this fraction of the previous period's: the motion decays to rest within two
/// periods' travel, as a drive's controlled stop does, instead of stopping dead, and a
/// command resumed after one lost period meets no step in velocity.
pub const HOLD_DECAY: f64 = 0.5;

/// Copies of a final message (a stop, a bye) sent, since nothing answers them.
pub const FINAL_COPIES: usize = 3;

/// A plant the robot side can serve: the controller's hardware interface, the ground truth,
/// and what the state message reports besides.
pub trait Rig: HardwareInterface + GroundTruth {
    /// Joint angles, rad, base to wrist roll (`None` for a plant without joints).
    fn joint_angles_rad(&self) -> Option<[f64; 5]>;
    /// Physics steps taken so far.
    fn physics_steps(&self) -> u64;
}

impl Rig for World {
    fn joint_angles_rad(&self) -> Option<[f64; 5]> {
        Some(self.joint_angles())
    }

    fn physics_steps(&self) -> u64 {
        World::physics_steps(self)
    }
}

impl<W: Wall> Rig for SpringWallPlant<W> {
    fn joint_angles_rad(&self) -> Option<[f64; 5]> {
        None
    }

    fn physics_steps(&self) -> u64 {
        0
    }
}

impl Rig for ScenarioPlant {
    fn joint_angles_rad(&self) -> Option<[f64; 5]> {
        match self {
            Self::Ideal(_) => None,
            Self::Rapier(world) => Some(world.joint_angles()),
        }
    }

    fn physics_steps(&self) -> u64 {
        ScenarioPlant::physics_steps(self)
    }
}

/// How `serve` runs its sessions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServeOptions {
    /// Lockstep, or real time at a pace.
    pub pacing: Pacing,
    /// Periods without a valid command after which the arm stops (default 3), and the least
    /// wall-clock time of that silence.
    pub watchdog: Watchdog,
    /// Silence after which a state is sent again, in lockstep and for a session's first
    /// state, wall clock, s.
    pub resend_s: f64,
}

/// What the robot side did in one control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotRow {
    /// The period, the sequence number of its state.
    pub period: u64,
    /// Simulated time at its start, s.
    pub time_s: f64,
    /// The state the applied command answered (`None`: the arm held).
    pub answered: Option<u64>,
    /// The displacement applied over the period, task frame, m (when holding, the decaying
    /// remainder of the last command's; zero in the period the watchdog expired, after which
    /// the arm is not moved).
    pub displacement_t: Vector3<f64>,
    /// Periods in a row without a valid command, this one included.
    pub missed_periods: u32,
    /// Whether the paced schedule slipped this period because the robot side itself was
    /// late (so the controller still had half a period to answer).
    pub slipped: bool,
    /// The tool centre the state reported, task frame T, m.
    pub tool_centre_t: Point3<f64>,
    /// The force the state reported, turned into the task frame T, N.
    pub force_t: Vector3<f64>,
    /// The simulation's ground truth at the state.
    pub truth: SimTruth,
}

/// How a session ended.
#[derive(Debug, Clone, PartialEq)]
pub enum SessionEnd {
    /// The controller said its run was over.
    Bye {
        /// Whether the run met its goal.
        completed: bool,
        /// How it ended, as the controller put it.
        reason: String,
    },
    /// No valid command for the watchdog's periods: the arm holds.
    Watchdog {
        /// Periods without a valid command.
        periods: u32,
        /// Wall-clock time since the last valid command, ms.
        waited_ms: f64,
        /// Simulated time of the stop, s.
        time_s: f64,
    },
    /// The plant failed (out of reach, physics blow-up).
    Plant(String),
    /// The socket failed.
    Socket(String),
}

impl From<Bye> for SessionEnd {
    fn from(bye: Bye) -> Self {
        Self::Bye {
            completed: bye.completed,
            reason: bye.reason,
        }
    }
}

impl SessionEnd {
    /// One line for summaries.
    pub fn describe(&self) -> String {
        match self {
            Self::Bye { reason, .. } => format!("controller ended its run: {reason}"),
            Self::Watchdog {
                periods,
                waited_ms,
                time_s,
            } => format!(
                "watchdog: no valid command for {periods} periods ({waited_ms:.0} ms), arm held at t = {time_s:.3} s"
            ),
            Self::Plant(message) => format!("plant: {message}"),
            Self::Socket(message) => format!("socket: {message}"),
        }
    }

    /// Whether the robot side stopped on its own (anything but the controller's bye).
    pub fn is_stop(&self) -> bool {
        !matches!(self, Self::Bye { .. })
    }
}

/// One session: one run of one of the scenario's controllers.
#[derive(Debug, Clone)]
pub struct SessionRecord {
    /// Which of the scenario's controllers ran.
    pub run_index: u32,
    /// The controller's address.
    pub peer: SocketAddr,
    /// Every period served.
    pub rows: Vec<RobotRow>,
    /// How it ended.
    pub end: SessionEnd,
    /// The link's counts over the session (its hello included).
    pub stats: LinkStats,
}

/// A session's summary, as `serve.json` reports it.
#[derive(Debug, Clone, Serialize)]
pub struct SessionSummary {
    /// Which of the scenario's controllers ran.
    pub run_index: u32,
    /// The controller's address.
    pub peer: String,
    /// Periods served.
    pub periods: u64,
    /// Periods with a command applied.
    pub commands_applied: u64,
    /// Periods the arm held for want of a valid command.
    pub held_periods: u64,
    /// The last period with a command applied.
    pub last_applied_period: Option<u64>,
    /// Periods whose deadline slipped because the robot side itself ran late.
    pub slipped_periods: u64,
    /// Simulated time at the end, s.
    pub end_time_s: f64,
    /// How it ended, one line.
    pub end: String,
    /// Whether the robot side stopped on its own.
    pub stopped: bool,
    /// The link's counts.
    pub link: LinkStats,
}

impl SessionRecord {
    /// The summary.
    pub fn summary(&self) -> SessionSummary {
        let applied = self.rows.iter().filter(|r| r.answered.is_some()).count() as u64;
        SessionSummary {
            run_index: self.run_index,
            peer: self.peer.to_string(),
            periods: self.rows.len() as u64,
            commands_applied: applied,
            held_periods: self.rows.len() as u64 - applied,
            last_applied_period: self
                .rows
                .iter()
                .rev()
                .find(|r| r.answered.is_some())
                .map(|r| r.period),
            slipped_periods: self.rows.iter().filter(|r| r.slipped).count() as u64,
            end_time_s: self.rows.last().map_or(0.0, |r| r.time_s),
            end: self.end.describe(),
            stopped: self.end.is_stop(),
            link: self.stats,
        }
    }
}

/// Checks a hello against what this robot side serves next: `Err` is the refusal's reason.
pub fn check_hello(
    hello: &Hello,
    scenario: &str,
    scenario_crc: u32,
    run_index: u32,
    period_s: f64,
) -> Result<(), String> {
    if hello.scenario != scenario {
        return Err(one_line_text(&format!(
            "this robot side serves scenario {scenario}, not {}",
            hello.scenario
        )));
    }
    if hello.scenario_crc != scenario_crc {
        return Err(format!(
            "scenario {scenario} differs between the two sides (another file, or another --seed)"
        ));
    }
    if hello.run_index != run_index {
        return Err(format!(
            "this robot side serves run {run_index} next, not {}",
            hello.run_index
        ));
    }
    if hello.period_s != period_s {
        return Err(format!(
            "the control period is {period_s} s here, {} s there",
            hello.period_s
        ));
    }
    Ok(())
}

/// What one incoming datagram means to a session.
enum Event {
    /// A valid command.
    Command(Command),
    /// The controller's bye.
    Bye(Bye),
    /// Nothing to act on (counted).
    Nothing,
}

/// A session under way: the bookkeeping of sequence numbers and the watchdog.
struct Session<'a> {
    endpoint: &'a mut Endpoint,
    welcome: Welcome,
    peer: SocketAddr,
    options: ServeOptions,
    /// The state sent this period.
    seq: u64,
    /// The state the last applied command answered.
    last_answered: Option<u64>,
    /// The highest command sequence number seen.
    highest_command: Option<u64>,
}

impl Session<'_> {
    fn send(&mut self, message: &Message, resent: bool) -> Result<(), SessionEnd> {
        self.endpoint
            .send(message, self.peer, resent)
            .map_err(|e| SessionEnd::Socket(e.to_string()))
    }

    fn receive(&mut self, deadline: Instant) -> Result<Option<Event>, SessionEnd> {
        let incoming = self
            .endpoint
            .receive(deadline)
            .map_err(|e| SessionEnd::Socket(e.to_string()))?;
        Ok(incoming.map(|incoming| self.judge(incoming)))
    }

    fn judge(&mut self, incoming: Incoming) -> Event {
        let session = self.welcome.session;
        let stats = self.endpoint.stats_mut();
        let message = match incoming {
            Incoming::Message(message, _) => message,
            Incoming::OtherVersion(..) => return Event::Nothing,
        };
        match message {
            Message::Command(command) if command.session != session => {
                stats.dropped.wrong_session += 1;
                Event::Nothing
            }
            Message::Command(command) => {
                match self.highest_command {
                    Some(h) if command.seq == h => {
                        stats.dropped.duplicate += 1;
                        return Event::Nothing;
                    }
                    Some(h) if command.seq < h => {
                        stats.dropped.out_of_order += 1;
                        return Event::Nothing;
                    }
                    _ => self.highest_command = Some(command.seq),
                }
                let period = self.welcome.period_s;
                let too_fast = Vector3::from(command.displacement_t).norm()
                    > MAX_SPEED_M_S * command.duration_s;
                if command.answers > self.seq
                    || (command.duration_s - period).abs() > 1e-9 * period
                    || too_fast
                {
                    stats.dropped.invalid += 1;
                    return Event::Nothing;
                }
                let superseded = self.last_answered.is_some_and(|a| command.answers <= a);
                let too_old = self.seq - command.answers > u64::from(self.options.watchdog.periods);
                if superseded || too_old {
                    stats.dropped.stale += 1;
                    return Event::Nothing;
                }
                stats.accepted += 1;
                Event::Command(command)
            }
            Message::Bye(bye) if bye.session == session => {
                stats.accepted += 1;
                Event::Bye(bye)
            }
            Message::Hello(hello) if hello.session == session => {
                // Our welcome was lost: say it again.
                stats.accepted += 1;
                let welcome = Message::Welcome(self.welcome.clone());
                let _ = self.endpoint.send(&welcome, self.peer, true);
                Event::Nothing
            }
            Message::Bye(_) => {
                stats.dropped.wrong_session += 1;
                Event::Nothing
            }
            _ => {
                stats.dropped.unexpected += 1;
                Event::Nothing
            }
        }
    }

    /// Waits for the command answering the current state, sending the state again after
    /// each silence of `resend_s`: `Ok(None)` when the watchdog's periods pass in silence.
    fn wait_in_lockstep(&mut self, state: &Message) -> Result<Option<Command>, SessionEnd> {
        let resend = Duration::from_secs_f64(self.options.resend_s);
        for silence in 0..self.options.watchdog.periods {
            if silence > 0 {
                self.send(state, true)?;
            }
            let deadline = Instant::now() + resend;
            while let Some(event) = self.receive(deadline)? {
                match event {
                    Event::Command(command) => return Ok(Some(command)),
                    Event::Bye(bye) => return Err(bye.into()),
                    Event::Nothing => {}
                }
            }
        }
        Ok(None)
    }

    /// Takes every valid command received by `deadline`: the freshest one, if any.
    fn collect_until(&mut self, deadline: Instant) -> Result<Option<Command>, SessionEnd> {
        let mut freshest: Option<Command> = None;
        while let Some(event) = self.receive(deadline)? {
            match event {
                Event::Command(command) => {
                    if freshest.is_some() {
                        self.endpoint.stats_mut().dropped.stale += 1;
                    }
                    freshest = Some(command);
                }
                Event::Bye(bye) => return Err(bye.into()),
                Event::Nothing => {}
            }
        }
        Ok(freshest)
    }
}

/// Serves one session on `rig` to `peer`, after `welcome` was sent. Returns every period
/// served and how it ended; the arm is left where it stopped.
pub fn run_session<R>(
    endpoint: &mut Endpoint,
    welcome: Welcome,
    peer: SocketAddr,
    rig: &mut R,
    options: ServeOptions,
) -> (Vec<RobotRow>, SessionEnd)
where
    R: Rig,
    R::Error: std::fmt::Display,
{
    let period_s = welcome.period_s;
    let wall_period = match options.pacing {
        Pacing::RealTime { pace } => Some(Duration::from_secs_f64(period_s / pace)),
        Pacing::Lockstep => None,
    };
    let mut session = Session {
        endpoint,
        welcome,
        peer,
        options,
        seq: 0,
        last_answered: None,
        highest_command: None,
    };
    let mut rows = Vec::new();
    let mut missed = 0u32;
    // The displacement applied last period, m.
    let mut last_motion = Vector3::zeros();
    let mut last_valid = Instant::now();
    let watchdog_min = Duration::from_secs_f64(options.watchdog.min_s);
    // The paced schedule's last deadline: set once the first command is applied.
    let mut last_deadline: Option<Instant> = None;
    let end = loop {
        let measurement = match rig.read() {
            Ok(measurement) => measurement,
            Err(error) => break SessionEnd::Plant(error.to_string()),
        };
        let status = if missed == 0 {
            RobotStatus::Running
        } else {
            RobotStatus::Holding {
                missed_periods: missed,
            }
        };
        let truth = truth(rig);
        let state = Message::State(Box::new(State::from_measurement(
            session.welcome.session,
            session.seq,
            &measurement,
            rig.joint_angles_rad(),
            status,
            Some(truth),
        )));
        if let Err(end) = session.send(&state, false) {
            break end;
        }
        let sent_at = Instant::now();
        let mut slipped = false;
        let waited = wall_period.is_none() || last_deadline.is_none();
        let command = match (wall_period, last_deadline) {
            (Some(period), Some(last)) => {
                // The simulator's own lateness (descheduled, a slow step) is not the link's:
                // when the schedule would leave the controller less than half a period to
                // answer, the schedule slips.
                let earliest = sent_at + period / 2;
                let deadline = (last + period).max(earliest);
                slipped = deadline > last + period;
                last_deadline = Some(deadline);
                session.collect_until(deadline)
            }
            _ => session.wait_in_lockstep(&state),
        };
        let command = match command {
            Ok(command) => command,
            Err(end) => break end,
        };
        let watchdog = options.watchdog.periods;
        if command.is_none() {
            missed += if waited { watchdog } else { 1 };
        }
        // In lockstep the wait itself counted the watchdog's silences; paced, the periods
        // must also have lasted the watchdog's wall-clock floor.
        let expired = command.is_none()
            && missed >= watchdog
            && (waited || last_valid.elapsed() >= watchdog_min);
        let applied = match command {
            Some(command) => {
                missed = 0;
                last_valid = Instant::now();
                session.last_answered = Some(command.answers);
                command.cartesian()
            }
            // Expired: the arm is not moved again.
            None if expired => CartesianCommand::hold(period_s),
            None => {
                // Brought to rest, not stopped dead: a step in velocity rings the sensor's
                // flexure (about Δv·√(k·m), 0.45 N for 18 mm/s), and in free space the
                // controller took that for a contact.
                let decay = if missed == 1 { 1.0 } else { HOLD_DECAY };
                CartesianCommand {
                    displacement_t: last_motion * decay,
                    duration_s: period_s,
                }
            }
        };
        last_motion = applied.displacement_t;
        rows.push(RobotRow {
            period: session.seq,
            time_s: measurement.time_s,
            answered: command.map(|c| c.answers),
            displacement_t: applied.displacement_t,
            missed_periods: missed,
            slipped,
            tool_centre_t: measurement.tool_centre_t,
            force_t: measurement.force_t(),
            truth,
        });
        if expired {
            // Hold: no more motion, and say so.
            break SessionEnd::Watchdog {
                periods: missed,
                waited_ms: last_valid.elapsed().as_secs_f64() * 1e3,
                time_s: measurement.time_s,
            };
        }
        if let Err(error) = rig.write(&applied) {
            break SessionEnd::Plant(error.to_string());
        }
        if last_deadline.is_none() && command.is_some() {
            // Period 1 ends one wall period from now.
            last_deadline = Some(Instant::now());
        }
        session.seq += 1;
    };
    if end.is_stop() {
        announce_stop(&mut session, rig, &end);
    }
    (rows, end)
}

/// Tells the controller the arm has stopped: a last state with the stop's reason, sent a
/// few times since nothing acknowledges it.
fn announce_stop<R: Rig>(session: &mut Session<'_>, rig: &mut R, end: &SessionEnd) {
    let Ok(measurement) = rig.read() else {
        return;
    };
    let state = Message::State(Box::new(State::from_measurement(
        session.welcome.session,
        session.seq + 1,
        &measurement,
        rig.joint_angles_rad(),
        RobotStatus::Stopped {
            reason: one_line_text(&end.describe()),
        },
        Some(truth(rig)),
    )));
    for copy in 0..FINAL_COPIES {
        let _ = session.send(&state, copy > 0);
    }
    // Let delayed copies leave before the caller stops flushing.
    let until = Instant::now() + Duration::from_millis(20);
    while let Ok(Some(_)) = session.endpoint.receive(until) {}
}

fn truth<R: Rig>(rig: &R) -> SimTruth {
    SimTruth {
        contact_force_t: rig.true_contact_force_t().into(),
        probe_centre_t: rig.true_probe_centre_t().coords.into(),
        physics_steps: rig.physics_steps(),
    }
}

#[cfg(test)]
mod tests {
    use std::net::UdpSocket;

    use nalgebra::{Point2, Vector2};

    use super::*;
    use crate::link::faults::FaultConfig;
    use crate::link::protocol::{self, encode};

    /// No wall anywhere: the plant moves freely.
    struct NoWall;

    impl Wall for NoWall {
        fn penetration(&self, _centre: Point2<f64>, _radius: f64) -> Vector2<f64> {
            Vector2::zeros()
        }
    }

    fn command(seq: u64, answers: u64) -> Vec<u8> {
        encode(&Message::Command(Command {
            session: 1,
            seq,
            answers,
            displacement_t: [1e-4, 0.0, 0.0],
            duration_s: 0.01,
        }))
    }

    /// The sequence numbers of the states waiting on `socket`, oldest first.
    fn states(socket: &UdpSocket, wait: Duration) -> Vec<u64> {
        socket.set_read_timeout(Some(wait)).unwrap();
        let mut seqs = Vec::new();
        let mut buffer = [0u8; 1024];
        while let Ok((n, _)) = socket.recv_from(&mut buffer) {
            if let Ok(Message::State(state)) = protocol::decode(&buffer[..n]) {
                seqs.push(state.seq);
            }
            socket
                .set_read_timeout(Some(Duration::from_millis(1)))
                .unwrap();
        }
        seqs
    }

    #[test]
    fn a_silence_shorter_than_the_floor_is_held_through_then_a_longer_one_stops_the_arm() {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        let mut endpoint = Endpoint::new(socket, FaultConfig::none(0), 1.0).unwrap();
        let robot = endpoint.local_addr().unwrap();
        let controller = UdpSocket::bind("127.0.0.1:0").unwrap();
        let peer = controller.local_addr().unwrap();
        let options = ServeOptions {
            pacing: Pacing::RealTime { pace: 1.0 },
            watchdog: Watchdog {
                periods: 3,
                min_s: 0.3,
            },
            resend_s: 0.5,
        };
        let welcome = Welcome {
            session: 1,
            run_index: 0,
            period_s: 0.01,
            pacing: options.pacing,
            resend_s: options.resend_s,
            watchdog_periods: 3,
        };
        let fake = std::thread::spawn(move || {
            // Answer the first state, then stay silent 100 ms: ten periods, more than the
            // watchdog's three but within its 300 ms floor; then answer the newest state and
            // fall silent for good.
            let first = states(&controller, Duration::from_secs(5));
            controller.send_to(&command(0, first[0]), robot).unwrap();
            std::thread::sleep(Duration::from_millis(100));
            let newest = *states(&controller, Duration::from_millis(20))
                .last()
                .unwrap();
            controller.send_to(&command(1, newest), robot).unwrap();
        });
        let mut plant = SpringWallPlant::new(NoWall, 5000.0, 0.005, Point2::origin());
        let (rows, end) = run_session(&mut endpoint, welcome, peer, &mut plant, options);
        fake.join().unwrap();
        let applied: Vec<usize> = (0..rows.len())
            .filter(|&i| rows[i].answered.is_some())
            .collect();
        assert_eq!(applied.len(), 2, "{rows:?}");
        assert!(applied[1] - applied[0] > 3, "held through {rows:?}");
        let SessionEnd::Watchdog {
            periods, waited_ms, ..
        } = end
        else {
            panic!("{end:?}");
        };
        assert!(waited_ms >= 300.0, "{waited_ms} ms");
        assert_eq!(periods as usize, rows.len() - 1 - applied[1]);
        // Every hold is no larger than the one before it, and the last moves nothing.
        for pair in rows[applied[1]..].windows(2) {
            assert!(pair[1].displacement_t.norm() <= pair[0].displacement_t.norm());
        }
        assert_eq!(rows.last().unwrap().displacement_t.norm(), 0.0);
    }
}

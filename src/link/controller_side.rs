//! The controller side of the link (`control`): the controller's [`HardwareInterface`]
//! implemented over UDP, so the unchanged [`crate::runner::run`] drives a robot in another
//! process.
//!
//! `read` waits for a fresh state (a sequence number above every one seen) and takes the
//! newest if several are waiting; `write` answers it. The watchdog: when no fresh state
//! comes for `watchdog.periods` periods of the robot's pace (or of its resend interval in
//! lockstep and for the first state), the link latches a safety stop, and every later read
//! fails with the same reason; so does a robot that reports it has stopped.

use std::io;
use std::net::SocketAddr;
use std::time::{Duration, Instant};

use nalgebra::{Point3, Vector3};
use thiserror::Error;

use super::endpoint::{Endpoint, Incoming};
use super::protocol::{
    self, Bye, Command, Hello, Message, Pacing, RobotStatus, SimTruth, Welcome, one_line_text,
};
use super::robot_side::FINAL_COPIES;
use super::watchdog::Watchdog;
use crate::controller::{CartesianCommand, HardwareInterface, Measurement};
use crate::runner::GroundTruth;

/// How often a hello is sent again while no answer comes, s.
pub const HELLO_RETRY_S: f64 = 0.1;

/// Why a session could not be opened.
#[derive(Debug, Error)]
pub enum ConnectError {
    /// Nothing answered.
    #[error("no answer from a robot side within {0:.1} s")]
    NoAnswer(f64),
    /// Nothing listens at the address (the host said so).
    #[error("nothing listens there (connection refused)")]
    NothingListens,
    /// The robot side speaks another protocol version.
    #[error("the robot side speaks protocol version {robot}, this controller {ours}")]
    Version {
        /// The robot side's version.
        robot: u16,
        /// Ours.
        ours: u16,
    },
    /// The robot side refused the hello.
    #[error("refused by the robot side: {0}")]
    Refused(String),
    /// The robot side's settings do not fit this controller.
    #[error("the robot side's control period is {robot} s, this controller's {ours} s")]
    Period {
        /// The robot side's period, s.
        robot: f64,
        /// Ours, s.
        ours: f64,
    },
    /// The socket failed.
    #[error("{0}")]
    Io(#[from] io::Error),
}

/// Why the link stopped the run.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LinkError {
    /// The controller side's watchdog: no fresh state in time.
    #[error("link watchdog: no fresh state for {periods} periods ({waited_ms:.1} ms), safety stop")]
    NoFreshState {
        /// The watchdog's periods.
        periods: u32,
        /// The wall-clock time waited, ms.
        waited_ms: f64,
    },
    /// The robot side reported a stop.
    #[error("robot side stopped: {0}")]
    RobotStopped(String),
    /// A state without the simulation's ground truth, which this controller side scores
    /// against.
    #[error("the robot side sends no simulation ground truth; scoring the run needs it")]
    NoTruth,
    /// The socket failed.
    #[error("link socket: {0}")]
    Socket(String),
}

/// The robot across the link, as the controller's hardware.
#[derive(Debug)]
pub struct LinkArm<'a> {
    endpoint: &'a mut Endpoint,
    peer: SocketAddr,
    welcome: Welcome,
    /// Periods of the robot side's pace without a fresh state before the safety stop.
    watchdog: Watchdog,
    /// The newest state's sequence number.
    last_seq: Option<u64>,
    /// The last command sent, resent when its state comes again.
    last_command: Option<Command>,
    next_command_seq: u64,
    truth: SimTruth,
    joint_angles_rad: Option<[f64; 5]>,
    latched: Option<LinkError>,
}

/// What a hello asks for.
#[derive(Debug, Clone)]
pub struct SessionRequest {
    /// A number drawn for the session.
    pub session: u64,
    /// The scenario's name.
    pub scenario: String,
    /// Its fingerprint.
    pub scenario_crc: u32,
    /// Which of its controllers runs.
    pub run_index: u32,
    /// The controller's period, s.
    pub period_s: f64,
}

/// Opens a session with the robot side at `peer`: sends the hello every
/// [`HELLO_RETRY_S`] until it is welcomed or refused, or `timeout` passes.
pub fn connect<'a>(
    endpoint: &'a mut Endpoint,
    peer: SocketAddr,
    request: &SessionRequest,
    watchdog: Watchdog,
    timeout: Duration,
) -> Result<LinkArm<'a>, ConnectError> {
    let hello = Message::Hello(Hello {
        session: request.session,
        scenario: one_line_text(&request.scenario),
        scenario_crc: request.scenario_crc,
        run_index: request.run_index,
        period_s: request.period_s,
    });
    endpoint.set_peer(Some(peer));
    let give_up = Instant::now() + timeout;
    let retry = Duration::from_secs_f64(HELLO_RETRY_S);
    let mut tries = 0u64;
    let welcome = 'welcomed: loop {
        let now = Instant::now();
        if now >= give_up {
            return Err(ConnectError::NoAnswer(timeout.as_secs_f64()));
        }
        endpoint.send(&hello, peer, tries > 0)?;
        tries += 1;
        let deadline = (now + retry).min(give_up);
        loop {
            let incoming = match endpoint.receive(deadline) {
                Ok(Some(incoming)) => incoming,
                Ok(None) => break,
                Err(error) if error.kind() == io::ErrorKind::ConnectionRefused => {
                    return Err(ConnectError::NothingListens);
                }
                Err(error) => return Err(error.into()),
            };
            match incoming {
                Incoming::OtherVersion(robot, _) => {
                    return Err(ConnectError::Version {
                        robot,
                        ours: protocol::PROTOCOL_VERSION,
                    });
                }
                Incoming::Message(Message::Welcome(w), _) if w.session == request.session => {
                    endpoint.stats_mut().accepted += 1;
                    break 'welcomed w;
                }
                Incoming::Message(Message::Refuse(r), _) if r.session == request.session => {
                    return Err(ConnectError::Refused(r.reason));
                }
                Incoming::Message(..) => endpoint.stats_mut().dropped.wrong_session += 1,
            }
        }
    };
    if let Pacing::RealTime { pace } = welcome.pacing {
        endpoint.set_pace(pace);
    }
    if welcome.period_s != request.period_s {
        return Err(ConnectError::Period {
            robot: welcome.period_s,
            ours: request.period_s,
        });
    }
    Ok(LinkArm {
        endpoint,
        peer,
        welcome,
        watchdog,
        last_seq: None,
        last_command: None,
        next_command_seq: 0,
        truth: SimTruth {
            contact_force_t: [0.0; 3],
            probe_centre_t: [0.0; 3],
            physics_steps: 0,
        },
        joint_angles_rad: None,
        latched: None,
    })
}

impl LinkArm<'_> {
    /// The robot side's settings.
    pub fn welcome(&self) -> &Welcome {
        &self.welcome
    }

    /// The newest state's joint angles, rad (`None` before the first, or on a plant without
    /// joints).
    pub fn joint_angles_rad(&self) -> Option<[f64; 5]> {
        self.joint_angles_rad
    }

    /// Physics steps the robot side had taken at the newest state.
    pub fn physics_steps(&self) -> u64 {
        self.truth.physics_steps
    }

    /// Ends the session: tells the robot side whether the run met its goal and why (a few
    /// copies, since nothing answers), and lets them leave.
    pub fn finish(self, completed: bool, reason: &str) {
        let bye = Message::Bye(Bye {
            session: self.welcome.session,
            completed,
            reason: one_line_text(reason),
        });
        for copy in 0..FINAL_COPIES {
            let _ = self.endpoint.send(&bye, self.peer, copy > 0);
        }
        let until = Instant::now() + Duration::from_millis(20);
        while let Ok(Some(_)) = self.endpoint.receive(until) {}
    }

    /// How long the watchdog waits for the next fresh state.
    fn watchdog_wait(&self) -> Duration {
        let period = match (self.welcome.pacing, self.last_seq) {
            (Pacing::RealTime { pace }, Some(_)) => self.welcome.period_s / pace,
            _ => self.welcome.resend_s,
        };
        Duration::from_secs_f64(
            (period * f64::from(self.watchdog.periods)).max(self.watchdog.min_s),
        )
    }

    fn latch(&mut self, error: LinkError) -> LinkError {
        self.latched = Some(error.clone());
        error
    }

    /// The next fresh state by `deadline`, dropping (and counting) everything else.
    fn fresh_state(&mut self, deadline: Instant) -> Result<Option<protocol::State>, LinkError> {
        loop {
            let incoming = match self.endpoint.receive(deadline) {
                Ok(incoming) => incoming,
                // The robot side's port closed: no state will come, and the watchdog says
                // so in its own time, as it would for a silent peer.
                Err(error) if error.kind() == io::ErrorKind::ConnectionRefused => continue,
                Err(error) => return Err(LinkError::Socket(error.to_string())),
            };
            let stats = self.endpoint.stats_mut();
            let state = match incoming {
                None => return Ok(None),
                Some(Incoming::Message(Message::State(state), _)) => *state,
                Some(Incoming::Message(Message::Welcome(w), _))
                    if w.session == self.welcome.session =>
                {
                    stats.dropped.duplicate += 1;
                    continue;
                }
                // Counted by the endpoint.
                Some(Incoming::OtherVersion(..)) => continue,
                Some(_) => {
                    stats.dropped.unexpected += 1;
                    continue;
                }
            };
            if state.session != self.welcome.session {
                stats.dropped.wrong_session += 1;
                continue;
            }
            match self.last_seq {
                Some(last) if state.seq == last => {
                    // The robot side sends a state again when our command did not reach
                    // it: answer again.
                    stats.dropped.duplicate += 1;
                    if let Some(command) = self.last_command {
                        let _ = self
                            .endpoint
                            .send(&Message::Command(command), self.peer, true);
                    }
                }
                Some(last) if state.seq < last => stats.dropped.out_of_order += 1,
                _ => {
                    stats.accepted += 1;
                    return Ok(Some(state));
                }
            }
        }
    }
}

impl GroundTruth for LinkArm<'_> {
    fn true_contact_force_t(&self) -> Vector3<f64> {
        Vector3::from(self.truth.contact_force_t)
    }

    fn true_probe_centre_t(&self) -> Point3<f64> {
        Point3::from(self.truth.probe_centre_t)
    }
}

impl HardwareInterface for LinkArm<'_> {
    type Error = LinkError;

    fn read(&mut self) -> Result<Measurement, LinkError> {
        if let Some(error) = &self.latched {
            return Err(error.clone());
        }
        let wait = self.watchdog_wait();
        let started = Instant::now();
        let Some(mut state) = self.fresh_state(started + wait)? else {
            let error = LinkError::NoFreshState {
                periods: self.watchdog.periods,
                waited_ms: started.elapsed().as_secs_f64() * 1e3,
            };
            return Err(self.latch(error));
        };
        // Newer states already waiting supersede it: act on the newest.
        self.last_seq = Some(state.seq);
        while let Some(newer) = self.fresh_state(Instant::now())? {
            self.endpoint.stats_mut().superseded += 1;
            self.last_seq = Some(newer.seq);
            state = newer;
        }
        if let RobotStatus::Stopped { reason } = &state.status {
            let error = LinkError::RobotStopped(reason.clone());
            return Err(self.latch(error));
        }
        let Some(truth) = state.sim_truth else {
            return Err(self.latch(LinkError::NoTruth));
        };
        self.truth = truth;
        self.joint_angles_rad = state.joint_angles_rad;
        Ok(state.measurement())
    }

    fn write(&mut self, command: &CartesianCommand) -> Result<(), LinkError> {
        let Some(answers) = self.last_seq else {
            return Ok(());
        };
        let command = Command {
            session: self.welcome.session,
            seq: self.next_command_seq,
            answers,
            displacement_t: command.displacement_t.into(),
            duration_s: command.duration_s,
        };
        self.next_command_seq += 1;
        self.last_command = Some(command);
        self.endpoint
            .send(&Message::Command(command), self.peer, false)
            .map_err(|e| self.latch(LinkError::Socket(e.to_string())))
    }
}

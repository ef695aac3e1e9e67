//! Serving a scenario (`serve`): each of its runs in turn, a fresh plant each, to the
//! controller whose hello names it; hellos of another scenario, other settings, another
//! run or another protocol version are refused with the reason.

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use super::endpoint::{Endpoint, Incoming};
use super::protocol::{Hello, Message, Refuse, Welcome, one_line_text};
use super::robot_side::{
    Rig, RobotRow, ServeOptions, SessionEnd, SessionRecord, check_hello, run_session,
};

/// A refusal of `hello`, for its sender.
pub fn refusal(session: u64, reason: &str) -> Message {
    Message::Refuse(Refuse {
        session,
        reason: one_line_text(reason),
    })
}

/// Everything `serve` did.
#[derive(Debug, Clone)]
pub struct ServeRecord {
    /// Every session, in order.
    pub sessions: Vec<SessionRecord>,
    /// Why serving ended, one line.
    pub end: String,
    /// Whether every run of the scenario was served to its controller's bye, each having
    /// met its goal.
    pub completed: bool,
    /// Hellos refused, one line each.
    pub refused: Vec<String>,
}

/// Builds the plant of run `run_index` of the scenario; the robot side serves it.
pub trait RigFactory {
    /// What goes wrong building a plant.
    type Error;
    /// The plant for one run, settled and tared, ready for its first read.
    fn build(&mut self, run_index: u32) -> Result<Box<dyn ServedRig>, Self::Error>;
}

/// A rig behind a trait object: [`Rig`] with its errors made text.
pub trait ServedRig {
    /// Serves one session on this rig (see [`run_session`]).
    fn serve(
        &mut self,
        endpoint: &mut Endpoint,
        welcome: Welcome,
        peer: SocketAddr,
        options: ServeOptions,
    ) -> (Vec<RobotRow>, SessionEnd);
}

impl<R> ServedRig for R
where
    R: Rig,
    R::Error: std::fmt::Display,
{
    fn serve(
        &mut self,
        endpoint: &mut Endpoint,
        welcome: Welcome,
        peer: SocketAddr,
        options: ServeOptions,
    ) -> (Vec<RobotRow>, SessionEnd) {
        run_session(endpoint, welcome, peer, self, options)
    }
}

/// What a served scenario is, as a hello must name it.
#[derive(Debug, Clone)]
pub struct ServedScenario {
    /// Its name.
    pub name: String,
    /// Its fingerprint.
    pub crc: u32,
    /// How many runs it has (its controllers).
    pub runs: u32,
    /// The control period, s.
    pub period_s: f64,
}

/// Serves every run of a scenario in order: for each, builds its plant, waits up to
/// `hello_timeout` for a controller's hello (refusing wrong ones, `log` told of each), and
/// serves the session. Ends after the last run, or at the first session that does not end
/// with the bye of a controller whose run met its goal.
pub fn serve<F: RigFactory>(
    scenario: &ServedScenario,
    factory: &mut F,
    endpoint: &mut Endpoint,
    options: ServeOptions,
    hello_timeout: Duration,
    mut log: impl FnMut(&str),
) -> Result<ServeRecord, F::Error> {
    let mut record = ServeRecord {
        sessions: Vec::new(),
        end: String::new(),
        completed: false,
        refused: Vec::new(),
    };
    for run_index in 0..scenario.runs {
        let mut rig = factory.build(run_index)?;
        let Some((hello, peer)) = wait_for_hello(
            scenario,
            run_index,
            endpoint,
            hello_timeout,
            &mut record,
            &mut log,
        ) else {
            record.end = format!(
                "no controller said hello for run {run_index} within {:.0} s",
                hello_timeout.as_secs_f64()
            );
            return Ok(record);
        };
        let welcome = Welcome {
            session: hello.session,
            run_index,
            period_s: scenario.period_s,
            pacing: options.pacing,
            resend_s: options.resend_s,
            watchdog_periods: options.watchdog.periods,
        };
        endpoint.set_peer(Some(peer));
        let sent = endpoint.send(&Message::Welcome(welcome.clone()), peer, false);
        let (rows, end) = match sent {
            Ok(()) => rig.serve(endpoint, welcome, peer, options),
            Err(error) => (Vec::new(), SessionEnd::Socket(error.to_string())),
        };
        endpoint.set_peer(None);
        let go_on = matches!(
            end,
            SessionEnd::Bye {
                completed: true,
                ..
            }
        );
        record.end = end.describe();
        record.sessions.push(SessionRecord {
            run_index,
            peer,
            rows,
            end,
            stats: std::mem::take(endpoint.stats_mut()),
        });
        if !go_on {
            return Ok(record);
        }
    }
    record.completed = true;
    Ok(record)
}

fn wait_for_hello(
    scenario: &ServedScenario,
    run_index: u32,
    endpoint: &mut Endpoint,
    timeout: Duration,
    record: &mut ServeRecord,
    log: &mut impl FnMut(&str),
) -> Option<(Hello, SocketAddr)> {
    let deadline = Instant::now() + timeout;
    let mut refuse = |endpoint: &mut Endpoint, session, from: SocketAddr, reason: String| {
        let line = format!("refused {from}: {reason}");
        log(&line);
        record.refused.push(line);
        let _ = endpoint.send(&refusal(session, &reason), from, false);
    };
    loop {
        match endpoint.receive(deadline) {
            Ok(None) => return None,
            Err(error) => {
                log(&format!("socket: {error}"));
                return None;
            }
            Ok(Some(Incoming::OtherVersion(version, from))) => refuse(
                endpoint,
                0,
                from,
                format!(
                    "protocol version {version}: this robot side speaks {}",
                    super::protocol::PROTOCOL_VERSION
                ),
            ),
            Ok(Some(Incoming::Message(Message::Hello(hello), from))) => {
                match check_hello(
                    &hello,
                    &scenario.name,
                    scenario.crc,
                    run_index,
                    scenario.period_s,
                ) {
                    Ok(()) => {
                        endpoint.stats_mut().accepted += 1;
                        return Some((hello, from));
                    }
                    Err(reason) => refuse(endpoint, hello.session, from, reason),
                }
            }
            Ok(Some(Incoming::Message(..))) => endpoint.stats_mut().dropped.unexpected += 1,
        }
    }
}

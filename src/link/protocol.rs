//! The wire protocol between the robot side (`serve`) and the controller side (`control`):
//! one message per UDP datagram, framed as
//!
//! | bytes | field |
//! |---|---|
//! | 0–3 | magic `SCBL` |
//! | 4–5 | protocol version, u16 little-endian ([`PROTOCOL_VERSION`]) |
//! | 6 … n−5 | the [`Message`], postcard-encoded |
//! | n−4 … n−1 | CRC-32 (IEEE) of bytes 0 … n−5, u32 little-endian |
//!
//! The frame (magic, version, checksum) never changes between versions, so a peer of another
//! version is recognised as such and refused rather than misread. postcard writes struct
//! fields in order, `f64` as 8 bytes little-endian, integers as LEB128 varints, enums as a
//! varint variant index, `Option` as a 0/1 byte then the value, fixed arrays element by
//! element and strings as a varint length then UTF-8. docs/link.md ("The protocol")
//! gives every message's layout.
//!
//! Units are SI (m, N, N·m, s, rad); frames as in [`crate::controller`]: T the task
//! (workpiece) frame, S the sensor frame.

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::controller::{CartesianCommand, Measurement, Wrench};

/// The protocol version this build speaks. A peer speaking another is refused at connect.
pub const PROTOCOL_VERSION: u16 = 1;

/// The first four bytes of every datagram.
pub const MAGIC: [u8; 4] = *b"SCBL";

/// The largest datagram either side sends or accepts, bytes. A state message is about 200.
pub const MAX_DATAGRAM: usize = 512;

/// Bytes of the frame around the message: magic, version and checksum.
const FRAME_BYTES: usize = 4 + 2 + 4;

/// The longest text a message may carry (a scenario name, a reason), bytes.
pub const MAX_TEXT: usize = 200;

/// Every message of the protocol.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Message {
    /// Controller → robot: asks for a session (one run of one of the scenario's controllers).
    Hello(Hello),
    /// Robot → controller: the session is open, with the robot side's settings.
    Welcome(Welcome),
    /// Robot → controller: the hello is refused, and why.
    Refuse(Refuse),
    /// Robot → controller, once a control period: the arm's state (boxed: it is most of
    /// the enum's size; postcard writes a box as its content).
    State(Box<State>),
    /// Controller → robot, once a control period: the motion for the next period.
    Command(Command),
    /// Controller → robot: the controller's run is over (finished, stopped, timed out).
    Bye(Bye),
}

/// A controller asking for a session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hello {
    /// A number the controller draws for the session; every later message of the session
    /// carries it, so datagrams of an earlier session are told apart.
    pub session: u64,
    /// The scenario's name, as the controller loaded it.
    pub scenario: String,
    /// A fingerprint of the scenario (CRC-32 of its settings), so both sides run the same.
    pub scenario_crc: u32,
    /// Which of the scenario's controllers runs (0 its own, 1 the compared one).
    pub run_index: u32,
    /// The controller's period, s.
    pub period_s: f64,
}

/// How the robot side paces its world.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Pacing {
    /// By the wall clock, `pace` times real time (1 is real time).
    RealTime {
        /// Simulated seconds per wall-clock second.
        pace: f64,
    },
    /// The world waits for the command answering each state: deterministic.
    Lockstep,
}

/// The robot side's answer to a hello.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Welcome {
    /// The session, as the hello drew it.
    pub session: u64,
    /// The run, as the hello asked.
    pub run_index: u32,
    /// The control period the robot steps, s.
    pub period_s: f64,
    /// How the robot paces its world.
    pub pacing: Pacing,
    /// How long the robot waits for a command before it sends the state again, in lockstep
    /// and for the first state of a session, s.
    pub resend_s: f64,
    /// Periods without a valid command after which the robot stops.
    pub watchdog_periods: u32,
}

/// A refused hello.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Refuse {
    /// The session the hello drew.
    pub session: u64,
    /// Why, one line.
    pub reason: String,
}

/// What the robot side is doing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum RobotStatus {
    /// Applying commands.
    Running,
    /// Holding position: this many periods in a row have had no valid command.
    Holding {
        /// Periods without a valid command so far.
        missed_periods: u32,
    },
    /// Stopped for good (watchdog, plant failure); the arm holds.
    Stopped {
        /// Why, one line.
        reason: String,
    },
}

/// Ground truth only a simulator has. A real robot sends `None`: nothing in the control
/// loop reads it; the controller side only records it so its trace and metrics score the run
/// against the truth exactly as `run` does.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SimTruth {
    /// The force the wall exerts on the probe, task frame T, N.
    pub contact_force_t: [f64; 3],
    /// Where the probe's centre really is, task frame T, m.
    pub probe_centre_t: [f64; 3],
    /// Physics steps the world has taken so far.
    pub physics_steps: u64,
}

/// The arm's state at the start of a control period.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// The session.
    pub session: u64,
    /// Sequence number: 0 for the first state of a session, one more each period. A
    /// resent state keeps its number.
    pub seq: u64,
    /// Simulated time of the reading, s.
    pub time_s: f64,
    /// Joint angles, rad, base to wrist roll (`None` on a plant without joints).
    pub joint_angles_rad: Option<[f64; 5]>,
    /// Tool-centre position C in T, m.
    pub tool_centre_t: [f64; 3],
    /// Sensor frame origin in T, m (the translation of X_TS).
    pub sensor_origin_t: [f64; 3],
    /// Sensor frame orientation in T, unit quaternion (i, j, k, w) (the rotation of X_TS).
    pub sensor_rotation_t: [f64; 4],
    /// The sensor's force, sensor frame S, N: the wrench the tool applies to the sensor.
    pub force_s: [f64; 3],
    /// The sensor's torque about S's origin, sensor frame S, N·m.
    pub torque_s: [f64; 3],
    /// What the robot side is doing.
    pub status: RobotStatus,
    /// Simulation only: the ground truth (a real robot leaves it `None`).
    pub sim_truth: Option<SimTruth>,
}

/// The motion for one control period.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Command {
    /// The session.
    pub session: u64,
    /// The controller's own sequence number: one more each command, kept when resent.
    pub seq: u64,
    /// The sequence number of the state this command answers.
    pub answers: u64,
    /// Tool-centre displacement over the period, task frame T, m.
    pub displacement_t: [f64; 3],
    /// The period the displacement is spread over, s.
    pub duration_s: f64,
}

/// The end of a controller's run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bye {
    /// The session.
    pub session: u64,
    /// Whether the run met its goal (otherwise the robot side serves no further run).
    pub completed: bool,
    /// How the run ended, one line: the `end` cell of the trace (`loop closed`, `stopped: …`,
    /// `not completed: …`).
    pub reason: String,
}

/// Why a datagram was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum DecodeError {
    /// Shorter than an empty frame.
    #[error("truncated")]
    Truncated,
    /// Longer than [`MAX_DATAGRAM`].
    #[error("oversized")]
    Oversized,
    /// Not this protocol.
    #[error("bad magic")]
    BadMagic,
    /// The checksum does not match (corrupt or cut short).
    #[error("bad checksum")]
    BadChecksum,
    /// This protocol, another version.
    #[error("protocol version {0}, this side speaks {PROTOCOL_VERSION}")]
    WrongVersion(u16),
    /// A well-framed datagram whose message does not decode or has bytes left over, or
    /// holds a non-finite number or an over-long text.
    #[error("malformed message")]
    Malformed,
}

/// Frames `message` into a datagram.
pub fn encode(message: &Message) -> Vec<u8> {
    encode_as(message, PROTOCOL_VERSION)
}

/// Frames `message` as protocol version `version` (tests speak other versions with it).
pub fn encode_as(message: &Message, version: u16) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(256);
    bytes.extend_from_slice(&MAGIC);
    bytes.extend_from_slice(&version.to_le_bytes());
    // Serialising our own message types into a Vec cannot fail.
    let body = postcard::to_allocvec(message).unwrap_or_default();
    bytes.extend_from_slice(&body);
    let crc = crc32fast::hash(&bytes);
    bytes.extend_from_slice(&crc.to_le_bytes());
    bytes
}

/// The protocol version a datagram's frame claims, once its magic and checksum hold; `None`
/// for anything that is not a whole frame of this protocol.
pub fn frame_version(bytes: &[u8]) -> Option<u16> {
    check_frame(bytes).ok()
}

fn check_frame(bytes: &[u8]) -> Result<u16, DecodeError> {
    if bytes.len() < FRAME_BYTES + 1 {
        return Err(DecodeError::Truncated);
    }
    if bytes.len() > MAX_DATAGRAM {
        return Err(DecodeError::Oversized);
    }
    if bytes[..4] != MAGIC {
        return Err(DecodeError::BadMagic);
    }
    let (framed, crc) = bytes.split_at(bytes.len() - 4);
    if crc32fast::hash(framed).to_le_bytes() != crc {
        return Err(DecodeError::BadChecksum);
    }
    Ok(u16::from_le_bytes([bytes[4], bytes[5]]))
}

/// Decodes one datagram, checking its frame, its version, that the message uses every byte,
/// and that every number in it is finite and every text short.
pub fn decode(bytes: &[u8]) -> Result<Message, DecodeError> {
    let version = check_frame(bytes)?;
    if version != PROTOCOL_VERSION {
        return Err(DecodeError::WrongVersion(version));
    }
    let body = &bytes[6..bytes.len() - 4];
    match postcard::take_from_bytes::<Message>(body) {
        Ok((message, rest)) if rest.is_empty() && message.is_sane() => Ok(message),
        _ => Err(DecodeError::Malformed),
    }
}

impl Message {
    /// Whether every number is finite and every text within [`MAX_TEXT`].
    fn is_sane(&self) -> bool {
        let finite = |values: &[f64]| values.iter().all(|v| v.is_finite());
        let short = |text: &str| text.len() <= MAX_TEXT;
        match self {
            Self::Hello(h) => short(&h.scenario) && finite(&[h.period_s]),
            Self::Welcome(w) => {
                let pace = match w.pacing {
                    Pacing::RealTime { pace } => pace,
                    Pacing::Lockstep => 1.0,
                };
                finite(&[w.period_s, w.resend_s, pace])
            }
            Self::Refuse(r) => short(&r.reason),
            Self::State(s) => {
                let status = match &s.status {
                    RobotStatus::Stopped { reason } => short(reason),
                    _ => true,
                };
                status
                    && finite(&[s.time_s])
                    && s.joint_angles_rad.is_none_or(|q| finite(&q))
                    && finite(&s.tool_centre_t)
                    && finite(&s.sensor_origin_t)
                    && finite(&s.sensor_rotation_t)
                    && finite(&s.force_s)
                    && finite(&s.torque_s)
                    && s.sim_truth
                        .is_none_or(|t| finite(&t.contact_force_t) && finite(&t.probe_centre_t))
            }
            Self::Command(c) => finite(&c.displacement_t) && finite(&[c.duration_s]),
            Self::Bye(b) => short(&b.reason),
        }
    }
}

/// Cuts `text` to at most [`MAX_TEXT`] bytes on a character boundary, on one line.
pub fn one_line_text(text: &str) -> String {
    let line = text.replace(['\n', '\r'], " ");
    let mut end = line.len().min(MAX_TEXT);
    while !line.is_char_boundary(end) {
        end -= 1;
    }
    line[..end].to_owned()
}

impl State {
    /// The measurement the state carries, as the controller reads it.
    pub fn measurement(&self) -> Measurement {
        let [i, j, k, w] = self.sensor_rotation_t;
        Measurement {
            time_s: self.time_s,
            tool_centre_t: Point3::from(self.tool_centre_t),
            pose_t_s: Isometry3::from_parts(
                Translation3::from(self.sensor_origin_t),
                // Sent as the sender's unit quaternion, bit for bit: renormalising would
                // change the last bits of every rotated force.
                UnitQuaternion::new_unchecked(Quaternion::new(w, i, j, k)),
            ),
            wrench_s: Wrench {
                force: Vector3::from(self.force_s),
                torque: Vector3::from(self.torque_s),
            },
        }
    }

    /// The fields of a state that come from a measurement.
    pub fn from_measurement(
        session: u64,
        seq: u64,
        measurement: &Measurement,
        joint_angles_rad: Option<[f64; 5]>,
        status: RobotStatus,
        sim_truth: Option<SimTruth>,
    ) -> Self {
        let q = measurement.pose_t_s.rotation.quaternion();
        Self {
            session,
            seq,
            time_s: measurement.time_s,
            joint_angles_rad,
            tool_centre_t: measurement.tool_centre_t.coords.into(),
            sensor_origin_t: measurement.pose_t_s.translation.vector.into(),
            sensor_rotation_t: [q.i, q.j, q.k, q.w],
            force_s: measurement.wrench_s.force.into(),
            torque_s: measurement.wrench_s.torque.into(),
            status,
            sim_truth,
        }
    }
}

impl Command {
    /// The Cartesian command it carries.
    pub fn cartesian(&self) -> CartesianCommand {
        CartesianCommand {
            displacement_t: Vector3::from(self.displacement_t),
            duration_s: self.duration_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state() -> Message {
        Message::State(Box::new(State {
            session: 7,
            seq: 42,
            time_s: 1.25,
            joint_angles_rad: Some([0.1, -0.2, 0.3, -0.4, 0.5]),
            tool_centre_t: [0.01, 0.02, 0.01],
            sensor_origin_t: [0.01, 0.02, 0.27],
            sensor_rotation_t: [1.0, 0.0, 0.0, 0.0],
            force_s: [5.3, -0.1, 0.0],
            torque_s: [0.0, 0.01, 0.0],
            status: RobotStatus::Holding { missed_periods: 1 },
            sim_truth: Some(SimTruth {
                contact_force_t: [5.4, 0.0, 0.0],
                probe_centre_t: [0.01, 0.02, 0.01],
                physics_steps: 420,
            }),
        }))
    }

    #[test]
    fn a_state_round_trips_bit_for_bit_and_fits_a_datagram() {
        let bytes = encode(&state());
        assert!(bytes.len() <= MAX_DATAGRAM, "{} bytes", bytes.len());
        assert_eq!(decode(&bytes), Ok(state()));
    }

    #[test]
    fn every_damaged_frame_is_named() {
        let bytes = encode(&state());
        assert_eq!(decode(&bytes[..5]), Err(DecodeError::Truncated));
        assert_eq!(
            decode(&bytes[..bytes.len() - 1]),
            Err(DecodeError::BadChecksum)
        );
        let mut flipped = bytes.clone();
        flipped[20] ^= 0x10;
        assert_eq!(decode(&flipped), Err(DecodeError::BadChecksum));
        let mut magic = bytes.clone();
        magic[0] = b'X';
        assert_eq!(decode(&magic), Err(DecodeError::BadMagic));
        assert_eq!(
            decode(&vec![0; MAX_DATAGRAM + 1]),
            Err(DecodeError::Oversized)
        );
        let other = encode_as(&state(), 2);
        assert_eq!(decode(&other), Err(DecodeError::WrongVersion(2)));
        assert_eq!(frame_version(&other), Some(2));
    }

    #[test]
    fn a_frame_with_bytes_left_over_or_a_nan_is_malformed() {
        // A valid message followed by a stray byte, framed with a correct checksum.
        let mut bytes = encode(&state());
        bytes.truncate(bytes.len() - 4);
        bytes.push(0);
        let crc = crc32fast::hash(&bytes);
        bytes.extend_from_slice(&crc.to_le_bytes());
        assert_eq!(decode(&bytes), Err(DecodeError::Malformed));
        let nan = Message::Command(Command {
            session: 1,
            seq: 1,
            answers: 1,
            displacement_t: [f64::NAN, 0.0, 0.0],
            duration_s: 0.01,
        });
        assert_eq!(decode(&encode(&nan)), Err(DecodeError::Malformed));
    }

    #[test]
    fn one_line_text_cuts_on_a_character_boundary() {
        let text = "é".repeat(MAX_TEXT);
        let cut = one_line_text(&text);
        assert!(cut.len() <= MAX_TEXT && cut.chars().all(|c| c == 'é'));
        assert_eq!(one_line_text("a\nb"), "a b");
    }
}

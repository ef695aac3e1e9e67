//! The controller across a real link: the robot side (`serve`: the simulated plant behind a
//! UDP socket) and the controller side (`control`: the controller's hardware interface over
//! UDP), the versioned wire protocol between them, seeded fault injection, and the counts of
//! what each side saw.
//!
//! The link lives beside the world, not in the controller: `controller/` stays free of
//! sockets, clocks and simulators, and drives a [`LinkArm`] exactly as it drives the
//! in-process world. Wall clocks ([`std::time::Instant`]) are read here only, for pacing,
//! watchdogs and fault delays.

mod controller_side;
mod endpoint;
mod faults;
mod files;
mod protocol;
mod robot_side;
mod serving;
mod stats;
mod watchdog;

pub use controller_side::{
    ConnectError, HELLO_RETRY_S, LinkArm, LinkError, SessionRequest, connect,
};
pub use endpoint::{Endpoint, Incoming};
pub use faults::{Fate, FaultConfig, FaultError, FaultyLink, MAX_DELAY_S};
pub use files::{LinkReport, LinkRun, ROBOT_TRACE_COLUMNS, ServeReport, write_link, write_serve};
pub use protocol::{
    Bye, Command, DecodeError, Hello, MAGIC, MAX_DATAGRAM, MAX_TEXT, Message, PROTOCOL_VERSION,
    Pacing, Refuse, RobotStatus, SimTruth, State, Welcome, decode, encode, encode_as,
    frame_version, one_line_text,
};
pub use robot_side::{
    FINAL_COPIES, HOLD_DECAY, MAX_SPEED_M_S, Rig, RobotRow, ServeOptions, SessionEnd,
    SessionRecord, SessionSummary, check_hello, run_session,
};
pub use serving::{RigFactory, ServeRecord, ServedRig, ServedScenario, refusal, serve};
pub use stats::{DropCounts, LinkStats};
pub use watchdog::{DEFAULT_WATCHDOG_MIN_S, DEFAULT_WATCHDOG_PERIODS, Watchdog};

/// The scenario's identity both sides compare at the hello: CRC-32 (IEEE, as zlib's `crc32`)
/// of the scenario file's bytes exactly as stored, followed by the seed in effect (the
/// file's `seed`, or `--seed`) as a u64 little-endian. A third party computes it from the
/// file alone (docs/link.md, "The scenario's identity").
pub fn scenario_identity(file_bytes: &[u8], seed: u64) -> u32 {
    let mut hasher = crc32fast::Hasher::new();
    hasher.update(file_bytes);
    hasher.update(&seed.to_le_bytes());
    hasher.finalize()
}

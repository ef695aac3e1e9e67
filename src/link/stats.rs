//! What one side of the link saw: datagrams sent and received, and every dropped one by
//! why it was dropped. Written into `link.json` (controller side) and `serve.json` (robot
//! side).

use serde::Serialize;

use super::protocol::DecodeError;

/// Datagram counters of one side of the link, over one session or a whole process.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct LinkStats {
    /// Datagrams handed to the link (before fault injection).
    pub sent: u64,
    /// Of those, resent ones (a state or command sent again after a silence, a hello
    /// retried).
    pub resent: u64,
    /// Sent datagrams the fault injection dropped.
    pub injected_losses: u64,
    /// Sent datagrams the fault injection held back behind the next one.
    pub injected_reorders: u64,
    /// Datagrams received.
    pub received: u64,
    /// Received datagrams used.
    pub accepted: u64,
    /// Received datagrams dropped, by reason.
    pub dropped: DropCounts,
    /// Fresh states the controller never used because a newer one had arrived with them.
    pub superseded: u64,
}

/// Dropped datagrams, by reason.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct DropCounts {
    /// Shorter than an empty frame.
    pub truncated: u64,
    /// Longer than the largest datagram.
    pub oversized: u64,
    /// Not this protocol.
    pub bad_magic: u64,
    /// Checksum mismatch (corrupt, or cut short).
    pub bad_checksum: u64,
    /// Another protocol version.
    pub wrong_version: u64,
    /// Well framed but not a valid message (undecodable, bytes left over, non-finite).
    pub malformed: u64,
    /// From an address other than the session's peer.
    pub wrong_peer: u64,
    /// Of another session (an earlier run's datagrams, a stranger's).
    pub wrong_session: u64,
    /// A sequence number already seen.
    pub duplicate: u64,
    /// A sequence number older than one already seen.
    pub out_of_order: u64,
    /// A command answering a state too old to act on (older than the watchdog's horizon or
    /// than the command last applied).
    pub stale: u64,
    /// A command whose motion the robot refuses (wrong period, too fast, answering a state
    /// not yet sent).
    pub invalid: u64,
    /// A valid message this side does not expect now (a state sent to the robot, a hello
    /// mid-session).
    pub unexpected: u64,
}

impl DropCounts {
    /// Counts a datagram the decoder refused.
    pub fn count_decode(&mut self, error: DecodeError) {
        match error {
            DecodeError::Truncated => self.truncated += 1,
            DecodeError::Oversized => self.oversized += 1,
            DecodeError::BadMagic => self.bad_magic += 1,
            DecodeError::BadChecksum => self.bad_checksum += 1,
            DecodeError::WrongVersion(_) => self.wrong_version += 1,
            DecodeError::Malformed => self.malformed += 1,
        }
    }

    /// All dropped datagrams.
    pub fn total(&self) -> u64 {
        self.truncated
            + self.oversized
            + self.bad_magic
            + self.bad_checksum
            + self.wrong_version
            + self.malformed
            + self.wrong_peer
            + self.wrong_session
            + self.duplicate
            + self.out_of_order
            + self.stale
            + self.invalid
            + self.unexpected
    }
}

//! One side's end of the link: a UDP socket, the fault shim in front of what it sends, the
//! decoder behind what it receives, and the counts of both.
//!
//! The socket is non-blocking and polled with short sleeps: a blocking read's timeout is
//! rounded to the kernel's scheduler tick (up to 4 ms), too coarse for a 1 ms period at
//! `--pace 10`, while a sleep is not.

use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use super::faults::{Fate, FaultConfig, FaultyLink};
use super::protocol::{self, DecodeError, MAX_DATAGRAM, Message};
use super::stats::LinkStats;

/// The longest sleep between two polls of the socket.
const POLL: Duration = Duration::from_micros(50);

/// What arrived.
#[derive(Debug, Clone, PartialEq)]
pub enum Incoming {
    /// A valid message of this protocol version.
    Message(Message, SocketAddr),
    /// A whole frame of another protocol version (already counted as dropped).
    OtherVersion(u16, SocketAddr),
}

/// A UDP socket with fault injection and counting.
#[derive(Debug)]
pub struct Endpoint {
    socket: UdpSocket,
    faults: FaultyLink<(Vec<u8>, SocketAddr)>,
    stats: LinkStats,
    /// The only address datagrams are accepted from, once known.
    peer: Option<SocketAddr>,
}

impl Endpoint {
    /// Wraps `socket`, injecting `faults` into what it sends, with link time running `pace`
    /// times the wall clock.
    pub fn new(socket: UdpSocket, faults: FaultConfig, pace: f64) -> io::Result<Self> {
        socket.set_nonblocking(true)?;
        Ok(Self {
            socket,
            faults: FaultyLink::new(faults, pace),
            stats: LinkStats::default(),
            peer: None,
        })
    }

    /// The address the socket is bound to.
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// Runs the fault shim's link time `pace` times the wall clock from now on.
    pub fn set_pace(&mut self, pace: f64) {
        self.faults.set_pace(pace);
    }

    /// Accepts datagrams from `peer` only from now on (`None`: from anyone).
    pub fn set_peer(&mut self, peer: Option<SocketAddr>) {
        self.peer = peer;
    }

    /// The counts so far.
    pub fn stats(&self) -> &LinkStats {
        &self.stats
    }

    /// The counts, for the side to add what only it can judge (sessions, sequence numbers).
    pub fn stats_mut(&mut self) -> &mut LinkStats {
        &mut self.stats
    }

    /// Hands `message` to the link for `to`; `resent` if it repeats one sent before.
    pub fn send(&mut self, message: &Message, to: SocketAddr, resent: bool) -> io::Result<()> {
        self.stats.sent += 1;
        if resent {
            self.stats.resent += 1;
        }
        match self
            .faults
            .submit((protocol::encode(message), to), Instant::now())
        {
            Fate::Lost => self.stats.injected_losses += 1,
            Fate::Held => self.stats.injected_reorders += 1,
            Fate::Delayed => {}
        }
        self.flush()
    }

    /// Sends whatever the fault shim has due.
    pub fn flush(&mut self) -> io::Result<()> {
        for (bytes, to) in self.faults.take_due(Instant::now()) {
            match self.socket.send_to(&bytes, to) {
                Ok(_) => {}
                // A full send buffer loses the datagram, as a congested network would; an
                // ICMP error reported here belongs to an earlier datagram (the receiver
                // reports a peer that is not there, see `receive`).
                Err(error)
                    if matches!(
                        error.kind(),
                        io::ErrorKind::WouldBlock | io::ErrorKind::ConnectionRefused
                    ) => {}
                Err(error) => return Err(error),
            }
        }
        Ok(())
    }

    /// The next datagram that decodes, from the peer (if one is set), received by
    /// `deadline`; `None` once the deadline has passed with nothing more. Every other
    /// datagram is counted and dropped. Datagrams already waiting are read even when the
    /// deadline has passed.
    pub fn receive(&mut self, deadline: Instant) -> io::Result<Option<Incoming>> {
        let mut buffer = [0u8; MAX_DATAGRAM + 1];
        loop {
            self.flush()?;
            match self.socket.recv_from(&mut buffer) {
                Ok((length, from)) => {
                    if let Some(incoming) = self.judge(&buffer[..length], from) {
                        return Ok(Some(incoming));
                    }
                }
                Err(error) if error.kind() == io::ErrorKind::WouldBlock => {
                    let now = Instant::now();
                    if now >= deadline {
                        return Ok(None);
                    }
                    let wake = self.faults.next_due().map_or(deadline, |d| d.min(deadline));
                    std::thread::sleep(wake.saturating_duration_since(now).min(POLL));
                }
                // An ICMP error from an earlier datagram (a peer that is gone): not this one's.
                Err(error) if error.kind() == io::ErrorKind::ConnectionReset => {}
                Err(error) => return Err(error),
            }
        }
    }

    fn judge(&mut self, bytes: &[u8], from: SocketAddr) -> Option<Incoming> {
        self.stats.received += 1;
        if self.peer.is_some_and(|peer| peer != from) {
            self.stats.dropped.wrong_peer += 1;
            return None;
        }
        match protocol::decode(bytes) {
            Ok(message) => Some(Incoming::Message(message, from)),
            Err(error) => {
                self.stats.dropped.count_decode(error);
                match error {
                    DecodeError::WrongVersion(version) => {
                        Some(Incoming::OtherVersion(version, from))
                    }
                    _ => None,
                }
            }
        }
    }
}

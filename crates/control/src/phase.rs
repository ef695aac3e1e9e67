//! What a controller is doing, and how and why its run ended: the vocabulary every controller
//! the rig drives reports in.

/// Why the run ended well.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FinishReason {
    /// Back at the first contact point after going round.
    LoopClosed,
    /// The configured path length was travelled.
    TravelDone,
}

impl FinishReason {
    /// Every reason, in declaration order.
    pub const ALL: [Self; 2] = [Self::LoopClosed, Self::TravelDone];

    /// The reason in words, as traces and reports write it: `loop closed`, `travel done`.
    pub fn name(self) -> &'static str {
        match self {
            Self::LoopClosed => "loop closed",
            Self::TravelDone => "travel done",
        }
    }
}

impl std::fmt::Display for FinishReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Why the controller stopped the arm. A stop is latched: every later command is zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StopReason {
    /// The in-plane force exceeded the limit.
    OverForce {
        /// The force read, N.
        force_n: f64,
    },
    /// The reading held a NaN or an infinity.
    NonFiniteInput,
    /// The time stamp did not increase.
    TimeNotIncreasing {
        /// The time stamp read, s.
        time_s: f64,
    },
    /// The tool centre was reported implausibly far from its start.
    OutOfWorkspace {
        /// Distance from the start, m.
        distance_m: f64,
    },
    /// No wall within the approach distance.
    NoContactFound {
        /// Distance searched, m.
        distance_m: f64,
    },
    /// Contact lost for longer than allowed.
    ContactLost {
        /// How long it has been lost, s.
        duration_s: f64,
    },
    /// The operator stopped the run (Ctrl-C, an emergency stop): not the law's decision and
    /// not a fault of the law, so a sweep keeps no result for it and runs it again.
    Interrupted,
    /// A reason of a controller's own, in words (for laws other than the paper's).
    Other(&'static str),
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::OverForce { force_n } => write!(f, "over-force: {force_n:.3} N"),
            Self::NonFiniteInput => write!(f, "non-finite value in the reading"),
            Self::TimeNotIncreasing { time_s } => {
                write!(f, "time stamp {time_s} s did not increase")
            }
            Self::OutOfWorkspace { distance_m } => {
                write!(f, "tool reported {:.1} mm from its start", distance_m * 1e3)
            }
            Self::NoContactFound { distance_m } => {
                write!(f, "no wall found within {:.1} mm", distance_m * 1e3)
            }
            Self::ContactLost { duration_s } => {
                write!(f, "contact lost for {duration_s:.3} s")
            }
            Self::Interrupted => f.write_str("interrupted by the operator"),
            Self::Other(reason) => f.write_str(reason),
        }
    }
}

/// What the controller is doing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Phase {
    /// Moving along the search direction with large steps until contact.
    Approach,
    /// In contact: pressing with the set force and feeding along the wall.
    Tracking,
    /// Contact lost: moving back toward the last known wall, feed stopped.
    Recovering {
        /// When contact was lost, s.
        since_s: f64,
    },
    /// Done; commands are zero.
    Finished(FinishReason),
    /// Safety stop; commands are zero.
    Stopped(StopReason),
}

impl Phase {
    /// Which phase it is, without its details.
    pub fn kind(&self) -> PhaseKind {
        match self {
            Self::Approach => PhaseKind::Approach,
            Self::Tracking => PhaseKind::Tracking,
            Self::Recovering { .. } => PhaseKind::Recovering,
            Self::Finished(_) => PhaseKind::Finished,
            Self::Stopped(_) => PhaseKind::Stopped,
        }
    }

    /// Short name for traces: approach, tracking, recovering, finished, stopped.
    pub fn name(&self) -> &'static str {
        self.kind().name()
    }

    /// Whether the run is over (finished or stopped).
    pub fn is_terminal(&self) -> bool {
        matches!(self, Self::Finished(_) | Self::Stopped(_))
    }
}

/// A [`Phase`] without its details: what a trace records each period (the details of how a
/// run ended are recorded once, at its end).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PhaseKind {
    /// [`Phase::Approach`].
    Approach,
    /// [`Phase::Tracking`]: in contact. The rig rebuilds the workpiece path from these
    /// periods only.
    Tracking,
    /// [`Phase::Recovering`].
    Recovering,
    /// [`Phase::Finished`].
    Finished,
    /// [`Phase::Stopped`].
    Stopped,
}

impl PhaseKind {
    /// Every kind, in the order a run passes through them.
    pub const ALL: [Self; 5] = [
        Self::Approach,
        Self::Tracking,
        Self::Recovering,
        Self::Finished,
        Self::Stopped,
    ];

    /// Short name for traces: approach, tracking, recovering, finished, stopped.
    pub fn name(self) -> &'static str {
        match self {
            Self::Approach => "approach",
            Self::Tracking => "tracking",
            Self::Recovering => "recovering",
            Self::Finished => "finished",
            Self::Stopped => "stopped",
        }
    }

    /// The kind a trace names, if `name` is one of [`Self::name`]'s.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|kind| kind.name() == name)
    }

    /// Whether the run is over (finished or stopped).
    pub fn is_terminal(self) -> bool {
        matches!(self, Self::Finished | Self::Stopped)
    }
}

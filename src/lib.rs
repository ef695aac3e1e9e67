//! scorbot-sim: a physics testbed for force-controlled contour tracking with a SCORBOT-ER VII
//! arm, after "Application of the force control on the working path tracking".
//!
//! SI units inside (m, N, s, rad). See docs/architecture.md for the architecture.
//!
//! The controller lives in its own crate, `scorbot-control` (nalgebra only, what a real
//! arm's driver depends on), re-exported here as [`controller`]; everything else is the rig.
#![warn(missing_docs)]

pub mod cli;
pub mod clock;
pub mod drive_effects;
pub mod equivalence;
pub mod identify;
pub mod law_bench;
pub mod link;
pub mod lockstep;
pub mod output;
pub mod parallel;
pub mod plant;
pub mod qualify;
pub mod replay;
pub mod report;
pub mod robot;
pub mod runner;
pub mod scenario;
pub mod sensor;
pub mod sweep;
pub mod trace;
pub mod tune;
pub mod workpiece;
pub mod world;

pub use scorbot_control as controller;
pub use scorbot_control::units;

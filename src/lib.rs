//! scorbot-sim: a physics testbed for force-controlled contour tracking with a SCORBOT-ER VII
//! arm, after "Application of the force control on the working path tracking".
//!
//! SI units inside (m, N, s, rad). See the README for the architecture.
#![warn(missing_docs)]

pub mod cli;
pub mod controller;
pub mod equivalence;
pub mod link;
pub mod output;
pub mod plant;
pub mod replay;
pub mod report;
pub mod robot;
pub mod runner;
pub mod scenario;
pub mod sensor;
pub mod sweep;
pub mod trace;
pub mod units;
pub mod workpiece;
pub mod world;

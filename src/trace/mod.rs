//! Traces of a run: where the periods of a replay go besides the metrics.
//!
//! - [`csv`]: `trace.csv`, one row per control period of every run.
//! - [`recording`]: the rerun sink. A [`Recorder`] watches a replay as an
//!   [`Observer`](crate::replay::Observer) and writes the 3D scene (arm, probe, force, wall,
//!   paths) and the force, error and step time series to an `.rrd` file or a live viewer.

pub mod csv;
pub mod recording;

pub use recording::{Recorder, RecordingError, RecordingTarget};

//! Traces of a run: where the periods of a replay go besides the metrics.
//!
//! - [`csv`]: `trace.csv`, one row per control period of every run, its columns documented.
//! - [`read`]: a trace read back, from `run` or recorded anywhere, for `score`.
//! - [`recording`]: the rerun sink. A [`Recorder`] watches a replay as an
//!   [`Observer`](crate::replay::Observer) and writes the 3D scene (arm, probe, force, wall,
//!   paths, friction and normal) and the force, error, step and μ̂ time series to an `.rrd`
//!   file or a live viewer.
//! - [`part_view`]: the recording's top-down view of the part (Fig. 8, live).
//! - `growing`: a path sent to rerun piece by piece while it grows, for both.

pub mod csv;
mod growing;
pub mod part_view;
pub mod read;
pub mod recording;

pub use recording::{Recorder, RecordingError, RecordingTarget};

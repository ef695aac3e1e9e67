//! The code that would run on the real arm: the self-tuning fuzzy compliant controller.
//!
//! It sees the arm only through [`HardwareInterface`] (read → update → write) and imports
//! nothing but nalgebra and the crate's unit constants: no simulator, no viewer, no files, no
//! clocks, no randomness. The same [`TrackingController`] drives the rapier world and could
//! drive a SCORBOT driver unchanged.
//!
//! - [`FuzzyStepLaw`]: Table 1 of the paper with exact centre-of-gravity defuzzification;
//!   [`ConstantStep`] is the paper's constant-step baseline; both behind [`StepLaw`].
//! - [`TrackingController`]: approach, tracking, recovery, loop closure and safety stops.
//! - [`ContactSample`] and [`RejectionFilter`]: radius compensation of the recorded tool path
//!   into the workpiece path, and the filter that drops improper samples first.

mod compensation;
mod error;
mod feed;
mod friction;
mod fuzzy;
mod interface;
mod membership;
mod operating_point;
mod sliding_onset;
mod step_law;
mod tracking;

pub use compensation::{
    ContactSample, FilterReport, NormalSource, RadiusCompensation, RejectReason, RejectionFilter,
    RejectionFilterConfig, Verdict,
};
pub use error::ConfigError;
pub use feed::FeedConfig;
pub use friction::{
    FrictionCompensation, FrictionConfig, FrictionEstimate, FrictionEstimator,
    normal_under_friction,
};
pub use fuzzy::{ErrorTerm, FuzzySets, FuzzyStepLaw, RULES, StepTerm};
pub use interface::{CartesianCommand, HardwareInterface, Measurement, Wrench};
pub use membership::Trapezoid;
pub use operating_point::{GainRange, OperatingPoint};
pub use step_law::{ConstantStep, StepLaw};
pub use tracking::{
    ControlStep, FinishReason, LoopClosure, Phase, SETPOINT_MATCH_FRACTION, SETTLED_FRACTION,
    StopReason, TrackingConfig, TrackingController, TravelDirection,
};

//! scorbot-control: the code that would run on the real arm. The open controller interface
//! and the paper's self-tuning fuzzy compliant controller, after "Application of the force
//! control on the working path tracking".
//!
//! It sees the arm only through [`HardwareInterface`] (read → update → write) and depends on
//! nothing but nalgebra and thiserror: no simulator, no viewer, no files, no sockets, no
//! clocks, no randomness, which the compiler enforces. The same [`TrackingController`] drives
//! the simulator's rapier world and could drive a SCORBOT driver unchanged.
//!
//! - [`Controller`] and [`ControlStep`]: the open interface the rig drives every controller
//!   through, the paper's or a user's; [`Phase`], [`FinishReason`] and [`StopReason`] say
//!   what a controller is doing and why its run ended.
//! - [`FuzzyStepLaw`]: Table 1 of the paper with exact centre-of-gravity defuzzification;
//!   [`ConstantStep`] is the paper's constant-step baseline; both behind [`StepLaw`].
//!   [`PiLaw`] (PI force control) and [`AdmittanceLaw`] (a virtual mass–damper) are the
//!   classical laws beside them, and [`CurvatureLaw`] the PI loop with the contour's
//!   orientation and curvature ([`ContourEstimator`]) fed forward; [`NormalLaw`] is any of
//!   the five.
//! - [`TrackingController`]: approach, tracking, recovery, loop closure and safety stops.
//! - [`StiffnessEstimator`]: the contact stiffness identified online, for radius
//!   compensation to use in place of the believed one once it is sure.
//! - [`fit_ring_gauge`]: probe qualification, the effective tool radius and the contact
//!   stiffness from a ring gauge of certified size.
//! - [`ContactSample`] and [`RejectionFilter`]: radius compensation of the recorded tool path
//!   into the workpiece path, and the filter that drops improper samples first;
//!   [`PathSmoothing`] smooths the kept samples' probe centres, with no lag, before the
//!   radius is added.
//!
//! SI units throughout (m, N, s, rad); [`units`] holds the one constant the paper's kgf needs.
#![warn(missing_docs)]

mod admittance_law;
mod compensation;
mod contour_estimate;
mod controller;
mod curvature_law;
mod direction;
mod error;
mod feed;
mod friction;
mod fuzzy;
mod gauge_fit;
mod interface;
mod membership;
mod normal_law;
mod operating_point;
mod path_smoothing;
mod phase;
mod pi_law;
mod sliding_onset;
mod step_law;
mod stiffness;
mod tracking;
pub mod units;

pub use admittance_law::{AdmittanceGains, AdmittanceLaw};
pub use compensation::{
    ContactSample, FilterReport, NormalSource, RadiusCompensation, RejectReason, RejectionFilter,
    RejectionFilterConfig, Verdict,
};
pub use contour_estimate::{ContourEstimate, ContourEstimator, ContourEstimatorConfig};
pub use controller::{BoxedController, ControlStep, Controller};
pub use curvature_law::{CurvatureConfig, CurvatureLaw};
pub use direction::TravelDirection;
pub use error::{ConfigError, Relation};
pub use feed::FeedConfig;
pub use friction::{
    FrictionCompensation, FrictionConfig, FrictionEstimate, FrictionEstimator,
    normal_under_friction,
};
pub use fuzzy::{ErrorTerm, FuzzySets, FuzzyStepLaw, RULES, StepTerm};
pub use gauge_fit::{GaugeFit, GaugeFitError, GaugeSample, fit_ring_gauge};
pub use interface::{CartesianCommand, HardwareInterface, Measurement, Wrench};
pub use membership::Trapezoid;
pub use normal_law::NormalLaw;
pub use operating_point::{GainRange, OperatingPoint};
pub use path_smoothing::PathSmoothing;
pub use phase::{FinishReason, Phase, PhaseKind, StopReason};
pub use pi_law::{PiGains, PiLaw};
pub use step_law::{ConstantStep, StepLaw};
pub use stiffness::{StiffnessConfig, StiffnessEstimate, StiffnessEstimator, StiffnessSource};
pub use tracking::{
    LoopClosure, SETPOINT_MATCH_FRACTION, SETTLED_FRACTION, TrackingConfig, TrackingController,
};

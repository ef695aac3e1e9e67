//! The law that moves the tool along the wall normal: how the normal motion answers the force
//! error. The tracking structure around it (approach, tracking, recovery, loop closure, safety
//! stops, the feed, the friction-aware normal) is the same for every law.

use super::admittance_law::AdmittanceLaw;
use super::pi_law::PiLaw;
use super::step_law::StepLaw;

/// Every normal law the tracking controller can run.
#[derive(Debug, Clone, PartialEq)]
#[expect(
    clippy::large_enum_variant,
    reason = "one law per controller, built once; boxing would only add an indirection to update()"
)]
pub enum NormalLaw {
    /// A memoryless step law: the paper's fuzzy law or its constant-step baseline.
    Step(StepLaw),
    /// PI force control.
    Pi(PiLaw),
    /// A virtual mass–damper driven by the force error.
    Admittance(AdmittanceLaw),
}

impl NormalLaw {
    /// The signed normal step for the force error `error_n` (N), m, positive toward the wall.
    /// `in_contact` is whether the tool is tracking the wall (a PI integrator runs only then).
    pub fn step_m(&mut self, error_n: f64, in_contact: bool) -> f64 {
        match self {
            Self::Step(law) => law.step_m(error_n),
            Self::Pi(law) => law.step_m(error_n, in_contact),
            Self::Admittance(law) => law.step_m(error_n),
        }
    }

    /// Short name for reports: `fuzzy`, `constant`, `pi` or `admittance`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Step(law) => law.name(),
            Self::Pi(_) => "pi",
            Self::Admittance(_) => "admittance",
        }
    }

    /// The memoryless step law, if this is one (its curve can be drawn).
    pub fn step_law(&self) -> Option<&StepLaw> {
        match self {
            Self::Step(law) => Some(law),
            _ => None,
        }
    }
}

impl From<StepLaw> for NormalLaw {
    fn from(law: StepLaw) -> Self {
        Self::Step(law)
    }
}

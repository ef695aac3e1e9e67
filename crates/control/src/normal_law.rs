//! The law that moves the tool along the wall normal: how the normal motion answers the force
//! error. The tracking structure around it (approach, tracking, recovery, loop closure, safety
//! stops, the feed, the friction-aware normal) is the same for every law.

use nalgebra::Vector2;

use super::admittance_law::AdmittanceLaw;
use super::curvature_law::CurvatureLaw;
use super::pi_law::PiLaw;
use super::step_law::StepLaw;

/// Every normal law the tracking controller can run.
#[derive(Debug, Clone, PartialEq)]
pub enum NormalLaw {
    /// A memoryless step law: the paper's fuzzy law or its constant-step baseline.
    Step(StepLaw),
    /// PI force control.
    Pi(PiLaw),
    /// A virtual mass–damper driven by the force error.
    Admittance(AdmittanceLaw),
    /// The PI loop with the contour's estimated orientation and curvature fed forward into
    /// the tangent and the feed.
    Curvature(CurvatureLaw),
}

impl NormalLaw {
    /// The signed normal step for the force error `error_n` (N), m, positive toward the wall.
    /// `in_contact` is whether the tool is tracking the wall (a PI integrator runs only then).
    pub fn step_m(&mut self, error_n: f64, in_contact: bool) -> f64 {
        match self {
            Self::Step(law) => law.step_m(error_n),
            Self::Pi(law) => law.step_m(error_n, in_contact),
            Self::Admittance(law) => law.step_m(error_n),
            Self::Curvature(law) => law.step_m(error_n, in_contact),
        }
    }

    /// Takes the wall normal in use this period (task plane) and the arc travelled since the
    /// last one, in contact: a law that estimates the contour learns from them.
    pub fn observe_wall(&mut self, normal_t: Vector2<f64>, arc_m: f64) {
        if let Self::Curvature(law) = self {
            law.observe_wall(normal_t, arc_m);
        }
    }

    /// The contact was lost: a law that estimates the contour forgets it.
    pub fn lose_wall(&mut self) {
        if let Self::Curvature(law) = self {
            law.lose_wall();
        }
    }

    /// The angle to turn the tangent ahead by for a travel of `travel_m` this period, rad
    /// (counter-clockwise positive): 0 but for a law that feeds the curvature forward.
    pub fn turn_ahead_rad(&self, travel_m: f64) -> f64 {
        match self {
            Self::Curvature(law) => law.turn_ahead_rad(travel_m),
            _ => 0.0,
        }
    }

    /// The fastest feed the law allows, m/s: infinite but for a law that slows on bends.
    pub fn feed_limit_m_s(&self) -> f64 {
        match self {
            Self::Curvature(law) => law.feed_limit_m_s(),
            _ => f64::INFINITY,
        }
    }

    /// Short name for reports: `fuzzy`, `constant`, `pi`, `admittance` or `curvature`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Step(law) => law.name(),
            Self::Pi(_) => "pi",
            Self::Admittance(_) => "admittance",
            Self::Curvature(_) => "curvature",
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

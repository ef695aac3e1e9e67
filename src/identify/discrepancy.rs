//! The discrepancy between a recorded run and its open-loop replay: every residual weighted
//! by the noise of what measured it, so that a residual of 1 is one standard deviation of
//! the measurement, and a model that is right leaves a discrepancy near 1 per force residual
//! (the noise floor) and near 0 per position residual.
//!
//! Per control period: the three force components (task frame) over the force's σ, and the
//! three tool-centre coordinates over [`POSITION_SIGMA_M`]. Per run: the first contact's
//! time (the in-plane force crossing the contact threshold, interpolated between periods)
//! over one control period.

use nalgebra::Vector3;
use serde::Serialize;

use super::open_loop::SimulatedRow;
use crate::runner::TraceRow;
use crate::scenario::Scenario;
use crate::sensor::SensorConfig;

/// The σ a tool-centre coordinate is weighted by with exact encoders, m: 1 µm, so that a
/// latency or a servo lag the positions show weighs against the force it moves. With
/// encoder counts ([`Weights::of`]) it is a count's quantisation at the tool instead.
pub const POSITION_SIGMA_M: f64 = 1e-6;

/// The arm's joints whose counts move the tool centre by the workpiece's distance from the
/// base (the waist, shoulder and elbow; the wrist's lever is the tool's few centimetres).
const ARM_JOINTS: usize = 3;

/// What each residual is divided by.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Weights {
    /// A force component's σ, N: the sensor's noise and its quantisation's √(q²/12)
    /// together, as the scenario's `[sensor]` table believes them.
    pub force_n: f64,
    /// A tool-centre coordinate's σ, m: [`POSITION_SIGMA_M`], or the quantisation of the
    /// arm's coarsest encoder at the tool where the scenario gives counts.
    pub position_m: f64,
    /// The first contact's σ, s: one control period.
    pub onset_s: f64,
    /// The in-plane force that marks contact, N (the scenario's compensation filter's).
    pub contact_threshold_n: f64,
}

impl Weights {
    /// The weights `scenario`'s beliefs give.
    pub fn of(scenario: &Scenario) -> Self {
        let force = &scenario.sensor.force;
        let force_n = (force.noise_std.powi(2) + force.resolution.powi(2) / 12.0).sqrt();
        Self {
            // An exact sensor is weighted as the paper's resolution would be.
            force_n: if force_n > 0.0 {
                force_n
            } else {
                SensorConfig::default().force.resolution / 12f64.sqrt()
            },
            position_m: encoder_sigma_m(scenario).max(POSITION_SIGMA_M),
            onset_s: scenario.period_s(),
            contact_threshold_n: scenario.filter.config().contact_threshold_n,
        }
    }
}

/// A tool-centre coordinate's quantisation σ from the coarsest of the arm's encoders, m:
/// one count (2π/counts rad) at the workpiece origin's distance from the base, over √12;
/// 0 with exact encoders.
fn encoder_sigma_m(scenario: &Scenario) -> f64 {
    let Some(joints) = &scenario.drive.joints else {
        return 0.0;
    };
    let [x_mm, y_mm] = scenario.spec.workpiece.origin_mm;
    let lever_m = x_mm.hypot(y_mm) * 1e-3;
    joints.encoder_counts_per_rev[..ARM_JOINTS]
        .iter()
        .filter(|&&counts| counts > 0.0)
        .map(|counts| lever_m * std::f64::consts::TAU / counts / 12f64.sqrt())
        .fold(0.0, f64::max)
}

/// A discrepancy and its parts: each the mean squared weighted residual of its kind.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Discrepancy {
    /// Over every residual.
    pub total: f64,
    /// Over the force components.
    pub force: f64,
    /// Over the tool-centre coordinates.
    pub position: f64,
    /// Over the first contacts.
    pub onset: f64,
}

/// Residuals per control period, then one for the first contact.
const PER_PERIOD: usize = 6;

/// The weighted residuals of `simulated` against `recorded` (the same periods): per period
/// three force then three position residuals, then the first contact's.
pub fn residuals(recorded: &[TraceRow], simulated: &[SimulatedRow], weights: &Weights) -> Vec<f64> {
    let mut out = Vec::with_capacity(recorded.len() * PER_PERIOD + 1);
    for (row, sim) in recorded.iter().zip(simulated) {
        out.extend(((row.force_t - sim.force_t) / weights.force_n).iter());
        out.extend(((row.tool_centre_t - sim.tool_centre_t) / weights.position_m).iter());
    }
    let times: Vec<f64> = recorded.iter().map(|row| row.time_s).collect();
    let recorded_onset = onset(&times, recorded.iter().map(|r| r.force_t), weights);
    let simulated_onset = onset(&times, simulated.iter().map(|r| r.force_t), weights);
    let end_s = times.last().copied().unwrap_or(0.0);
    out.push(
        match (recorded_onset, simulated_onset) {
            (Some(a), Some(b)) => a - b,
            (None, None) => 0.0,
            (Some(t), None) | (None, Some(t)) => end_s - t,
        } / weights.onset_s,
    );
    out
}

/// The parts of the discrepancy of `residuals`, laid out as [`residuals`] lays them out,
/// one run after another.
pub fn summarise(residual_runs: &[Vec<f64>]) -> Discrepancy {
    let mut sums = [0.0; 3];
    let mut counts = [0usize; 3];
    for residuals in residual_runs {
        let (periods, onset) = residuals.split_at(residuals.len().saturating_sub(1));
        for chunk in periods.chunks(PER_PERIOD) {
            let (force, position) = chunk.split_at(3);
            sums[0] += force.iter().map(|r| r * r).sum::<f64>();
            sums[1] += position.iter().map(|r| r * r).sum::<f64>();
            counts[0] += force.len();
            counts[1] += position.len();
        }
        sums[2] += onset.iter().map(|r| r * r).sum::<f64>();
        counts[2] += onset.len();
    }
    let mean = |i: usize| {
        if counts[i] == 0 {
            0.0
        } else {
            sums[i] / counts[i] as f64
        }
    };
    let total_count: usize = counts.iter().sum();
    Discrepancy {
        total: if total_count == 0 {
            0.0
        } else {
            sums.iter().sum::<f64>() / total_count as f64
        },
        force: mean(0),
        position: mean(1),
        onset: mean(2),
    }
}

/// When the in-plane force first reaches the contact threshold, s: linear between the two
/// periods either side of the crossing.
fn onset(
    times: &[f64],
    forces: impl Iterator<Item = Vector3<f64>>,
    weights: &Weights,
) -> Option<f64> {
    let threshold = weights.contact_threshold_n;
    let mut before: Option<(f64, f64)> = None;
    for (&time, force) in times.iter().zip(forces) {
        let magnitude = force.xy().norm();
        if magnitude >= threshold {
            return Some(match before {
                Some((t0, f0)) if magnitude > f0 => {
                    t0 + (time - t0) * (threshold - f0) / (magnitude - f0)
                }
                _ => time,
            });
        }
        before = Some((time, magnitude));
    }
    None
}

#[cfg(test)]
mod tests {
    use nalgebra::{Point3, UnitQuaternion};

    use super::*;

    fn weights() -> Weights {
        Weights {
            force_n: 0.5,
            position_m: 1e-6,
            onset_s: 0.01,
            contact_threshold_n: 1.0,
        }
    }

    fn row(time_s: f64, force_x: f64) -> TraceRow {
        TraceRow {
            time_s,
            phase: crate::controller::PhaseKind::Approach,
            tool_centre_t: Point3::origin(),
            force_t: Vector3::new(force_x, 0.0, 0.0),
            normal_force_n: 0.0,
            wall_normal_t: nalgebra::Vector2::zeros(),
            error_n: 0.0,
            normal_step_m: 0.0,
            feed_m_s: 0.0,
            friction: Default::default(),
            stiffness: Default::default(),
            true_force_t: Vector3::zeros(),
            probe_centre_t: Point3::origin(),
            command_t: None,
        }
    }

    fn sim(force_x: f64, x_m: f64) -> SimulatedRow {
        SimulatedRow {
            tool_centre_t: Point3::new(x_m, 0.0, 0.0),
            force_t: Vector3::new(force_x, 0.0, 0.0),
            rotation_t_s: UnitQuaternion::identity(),
        }
    }

    #[test]
    fn residuals_are_weighted_and_the_onset_interpolated() {
        // Recorded: 0, 0.5, 1.5 N at 0, 10, 20 ms: the 1 N threshold is crossed at 15 ms.
        // Simulated: 0, 1.0, 2.0 N: crossed at 10 ms exactly, half a period earlier.
        let recorded = [row(0.0, 0.0), row(0.01, 0.5), row(0.02, 1.5)];
        let simulated = [sim(0.0, 0.0), sim(1.0, 2e-6), sim(2.0, 0.0)];
        let r = residuals(&recorded, &simulated, &weights());
        assert_eq!(r.len(), 3 * 6 + 1);
        assert_eq!(r[6], -1.0); // (0.5 − 1.0) / 0.5
        assert_eq!(r[9], -2.0); // (0 − 2 µm) / 1 µm
        assert!((r[18] - 0.5).abs() < 1e-12, "onset residual {}", r[18]);
        let d = summarise(&[r]);
        assert!((d.force - (1.0 + 1.0) / 9.0).abs() < 1e-12);
        assert!((d.position - 4.0 / 9.0).abs() < 1e-12);
        assert!((d.onset - 0.25).abs() < 1e-12);
        assert!((d.total - (2.0 + 4.0 + 0.25) / 19.0).abs() < 1e-12);
    }

    #[test]
    fn a_contact_on_one_side_only_costs_the_rest_of_the_run() {
        let recorded = [row(0.0, 0.0), row(0.01, 0.0), row(0.02, 0.0)];
        let simulated = [sim(0.0, 0.0), sim(1.0, 0.0), sim(1.0, 0.0)];
        let r = residuals(&recorded, &simulated, &weights());
        assert!((r[18] - 1.0).abs() < 1e-12, "{}", r[18]);
    }
}

//! Probe qualification on a ring gauge: the effective tool radius and the contact stiffness
//! from the tool-centre path traced around a circular pocket of certified diameter, as a
//! coordinate measuring machine qualifies its stylus on a reference ring (ISO 10360-5).
//!
//! Inside a ring of certified radius R, a probe of radius r pressed on the wall has its
//! centre at R − r from the ring's centre C. The compliance c = 1/k between the measured
//! position p and the probe moves the probe by c·F along the whole measured force F (the
//! normal part into the pocket, and with friction a part along the wall), so the probe's
//! centre is p + c·F and |pᵢ + c·Fᵢ − C| = R − r. Traced at two or more forces, the ring gives
//! both unknowns: the reach ρ = R − r from the level of the circles, the compliance from how
//! far apart the measured ones lie.
//!
//! The fit is the least-squares solution of |pᵢ + c·Fᵢ − C| = ρ for (C, ρ, c) by
//! Gauss–Newton from the centroid, and its uncertainties are the standard errors of the
//! linearised fit, σ̂²(JᵀJ)⁻¹ with σ̂² the residual variance.

use nalgebra::{Matrix4, Point2, Vector2, Vector4};
use thiserror::Error;

/// One tool-centre sample on the gauge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaugeSample {
    /// Measured tool-centre position, m, task plane.
    pub tool_centre_t: Point2<f64>,
    /// Measured in-plane force on the tool (from the wall into the pocket), N.
    pub force_t: Vector2<f64>,
}

/// What the ring gave, SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaugeFit {
    /// The ring's centre, m, task plane.
    pub centre_t: Point2<f64>,
    /// The effective tool radius r = R − ρ, m.
    pub tool_radius_m: f64,
    /// Its standard error, m.
    pub tool_radius_std_error_m: f64,
    /// The contact stiffness k = 1/c, N/m.
    pub stiffness_n_per_m: f64,
    /// Its standard error, N/m.
    pub stiffness_std_error_n_per_m: f64,
    /// RMS of the residuals |pᵢ + c·Fᵢ − C| − ρ, m.
    pub residual_rms_m: f64,
    /// Samples fitted.
    pub samples: usize,
}

/// Why the ring could not qualify the probe.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GaugeFitError {
    /// Too few samples for four unknowns with residuals to spare.
    #[error("{samples} samples on the gauge; the fit needs at least {needed}")]
    TooFewSamples {
        /// Samples given.
        samples: usize,
        /// Samples needed.
        needed: usize,
    },
    /// The forces do not spread enough to tell the compliance from the radius.
    #[error(
        "the normal forces span {span_n:.3} N, less than {needed_n:.3} N: trace the gauge at two forces to tell the stiffness from the radius"
    )]
    ForcesTooAlike {
        /// Spread of the normal forces (largest − smallest), N.
        span_n: f64,
        /// The spread needed, N.
        needed_n: f64,
    },
    /// The samples do not go round the ring.
    #[error(
        "the samples cover {covered_deg:.0}° of the gauge; the fit needs at least {needed_deg:.0}°"
    )]
    TooLittleOfTheRing {
        /// Angle the samples cover about the fitted centre, degrees.
        covered_deg: f64,
        /// Angle needed, degrees.
        needed_deg: f64,
    },
    /// The fit did not give a physical probe.
    #[error("the fit gives {what}: the samples are not a probe inside this gauge")]
    Unphysical {
        /// What was wrong (a negative radius or stiffness, no convergence).
        what: String,
    },
}

/// The normal forces must span at least this fraction of their mean.
const MIN_FORCE_SPAN_FRACTION: f64 = 0.2;

/// The samples must cover at least this much of the ring, rad.
const MIN_COVERAGE_RAD: f64 = std::f64::consts::PI * 1.5;

/// Gauss–Newton stops when a step moves no parameter by more than this (m, or m/N scaled
/// by 1 N), or after [`MAX_ITERATIONS`].
const STEP_TOLERANCE: f64 = 1e-13;
const MAX_ITERATIONS: usize = 50;

/// Fits the effective tool radius and the contact stiffness to samples traced inside a ring
/// gauge of certified radius `gauge_radius_m`.
pub fn fit_ring_gauge(
    samples: &[GaugeSample],
    gauge_radius_m: f64,
) -> Result<GaugeFit, GaugeFitError> {
    const NEEDED: usize = 20;
    if samples.len() < NEEDED {
        return Err(GaugeFitError::TooFewSamples {
            samples: samples.len(),
            needed: NEEDED,
        });
    }
    let n = samples.len() as f64;
    let mut centre = Point2::from(
        samples
            .iter()
            .map(|s| s.tool_centre_t.coords)
            .sum::<Vector2<f64>>()
            / n,
    );
    // The forces' radial parts, for the check that they spread.
    let normal_forces = |centre: Point2<f64>| -> Vec<f64> {
        samples
            .iter()
            .map(|s| {
                let radial = s.tool_centre_t - centre;
                -s.force_t.dot(&radial) / radial.norm()
            })
            .collect()
    };
    let forces = normal_forces(centre);
    let (low, high) = forces
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &f| {
            (lo.min(f), hi.max(f))
        });
    let mean_force = forces.iter().sum::<f64>() / n;
    let needed_n = MIN_FORCE_SPAN_FRACTION * mean_force.abs();
    let span_n = high - low;
    if span_n.is_nan() || span_n < needed_n {
        return Err(GaugeFitError::ForcesTooAlike { span_n, needed_n });
    }
    let mut reach = samples
        .iter()
        .map(|s| (s.tool_centre_t - centre).norm())
        .sum::<f64>()
        / n;
    let mut compliance = 0.0;
    let mut normal_matrix = Matrix4::zeros();
    let mut converged = false;
    for _ in 0..MAX_ITERATIONS {
        let mut jtj = Matrix4::zeros();
        let mut jtr = Vector4::zeros();
        for sample in samples {
            let radial = sample.tool_centre_t + sample.force_t * compliance - centre;
            let distance = radial.norm();
            let unit = radial / distance;
            let residual = distance - reach;
            // Derivatives with respect to (C.x, C.y, ρ, c): the last column is in metres per
            // m/N, the force along the radius.
            let j = Vector4::new(-unit.x, -unit.y, -1.0, unit.dot(&sample.force_t));
            jtj += j * j.transpose();
            jtr += j * residual;
        }
        let Some(step) = jtj.cholesky().map(|c| -c.solve(&jtr)) else {
            return Err(GaugeFitError::Unphysical {
                what: "a singular fit".into(),
            });
        };
        centre += Vector2::new(step[0], step[1]);
        reach += step[2];
        compliance += step[3];
        normal_matrix = jtj;
        if step.amax() <= STEP_TOLERANCE {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(GaugeFitError::Unphysical {
            what: format!("no convergence in {MAX_ITERATIONS} iterations"),
        });
    }
    let coverage = angular_coverage(samples, centre);
    if coverage < MIN_COVERAGE_RAD {
        return Err(GaugeFitError::TooLittleOfTheRing {
            covered_deg: coverage.to_degrees(),
            needed_deg: MIN_COVERAGE_RAD.to_degrees(),
        });
    }
    let sum_sq: f64 = samples
        .iter()
        .map(|s| {
            let residual = (s.tool_centre_t + s.force_t * compliance - centre).norm() - reach;
            residual * residual
        })
        .sum();
    let variance = sum_sq / (n - 4.0);
    let covariance = normal_matrix
        .try_inverse()
        .ok_or_else(|| GaugeFitError::Unphysical {
            what: "a singular fit".into(),
        })?
        * variance;
    let tool_radius_m = gauge_radius_m - reach;
    if tool_radius_m.is_nan() || tool_radius_m <= 0.0 {
        return Err(GaugeFitError::Unphysical {
            what: format!("a tool radius of {:.4} mm", tool_radius_m * 1e3),
        });
    }
    if compliance.is_nan() || compliance <= 0.0 {
        return Err(GaugeFitError::Unphysical {
            what: format!("a compliance of {compliance:.3e} m/N"),
        });
    }
    let stiffness_n_per_m = 1.0 / compliance;
    Ok(GaugeFit {
        centre_t: centre,
        tool_radius_m,
        tool_radius_std_error_m: covariance[(2, 2)].sqrt(),
        stiffness_n_per_m,
        stiffness_std_error_n_per_m: covariance[(3, 3)].sqrt() * stiffness_n_per_m.powi(2),
        residual_rms_m: (sum_sq / n).sqrt(),
        samples: samples.len(),
    })
}

/// The angle the samples cover about `centre`: 2π less the largest gap between them, rad.
fn angular_coverage(samples: &[GaugeSample], centre: Point2<f64>) -> f64 {
    let mut angles: Vec<f64> = samples
        .iter()
        .map(|s| {
            let r = s.tool_centre_t - centre;
            r.y.atan2(r.x)
        })
        .collect();
    angles.sort_by(f64::total_cmp);
    let wrap = angles
        .first()
        .zip(angles.last())
        .map_or(std::f64::consts::TAU, |(first, last)| {
            first + std::f64::consts::TAU - last
        });
    let largest_gap = angles.windows(2).map(|w| w[1] - w[0]).fold(wrap, f64::max);
    std::f64::consts::TAU - largest_gap
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    /// Samples of a probe of radius `r` on a spring `k` inside a ring of radius `big_r`
    /// centred at `centre`, pressed at each of `forces` all the way round, sliding with
    /// friction `mu`: the probe on the wall, the force N·(−û + μ·t̂), the measured centre
    /// F/k behind the probe.
    fn ring(
        centre: Point2<f64>,
        big_r: f64,
        r: f64,
        k: f64,
        forces: &[f64],
        mu: f64,
    ) -> Vec<GaugeSample> {
        forces
            .iter()
            .flat_map(|&f| {
                (0..360).map(move |i| {
                    let angle = TAU * i as f64 / 360.0;
                    let unit = Vector2::new(angle.cos(), angle.sin());
                    let tangent = Vector2::new(-unit.y, unit.x);
                    let force_t = (-unit + tangent * mu) * f;
                    GaugeSample {
                        tool_centre_t: centre + unit * (big_r - r) - force_t / k,
                        force_t,
                    }
                })
            })
            .collect()
    }

    #[test]
    fn an_exact_ring_gives_the_radius_and_the_stiffness() {
        let centre = Point2::new(0.4, 0.1);
        let samples = ring(centre, 0.020, 0.005, 5000.0, &[2.7, 8.1], 0.0);
        let fit = fit_ring_gauge(&samples, 0.020).unwrap();
        assert!((fit.tool_radius_m - 0.005).abs() < 1e-12, "{fit:?}");
        assert!((fit.stiffness_n_per_m - 5000.0).abs() < 1e-6, "{fit:?}");
        assert!((fit.centre_t - centre).norm() < 1e-12);
        assert!(fit.residual_rms_m < 1e-12);
    }

    #[test]
    fn friction_along_the_wall_does_not_move_the_fit() {
        // The force leans by atan 0.3 along the wall, and on a 2 N/mm flexure moves the
        // probe 1.2 mm along it at 8.1 N: the fit follows the whole force.
        let samples = ring(Point2::origin(), 0.020, 0.005, 2000.0, &[2.7, 8.1], 0.3);
        let fit = fit_ring_gauge(&samples, 0.020).unwrap();
        assert!((fit.tool_radius_m - 0.005).abs() < 1e-12, "{fit:?}");
        assert!((fit.stiffness_n_per_m - 2000.0).abs() < 1e-6, "{fit:?}");
    }

    #[test]
    fn one_force_cannot_tell_stiffness_from_radius() {
        let samples = ring(Point2::origin(), 0.020, 0.005, 5000.0, &[5.4], 0.0);
        assert!(matches!(
            fit_ring_gauge(&samples, 0.020),
            Err(GaugeFitError::ForcesTooAlike { .. })
        ));
    }

    #[test]
    fn half_a_ring_is_not_enough() {
        let samples: Vec<_> = ring(Point2::origin(), 0.020, 0.005, 5000.0, &[2.7, 8.1], 0.0)
            .into_iter()
            .filter(|s| s.tool_centre_t.y > 0.0)
            .collect();
        assert!(matches!(
            fit_ring_gauge(&samples, 0.020),
            Err(GaugeFitError::TooLittleOfTheRing { .. })
        ));
    }

    #[test]
    fn a_gauge_smaller_than_the_path_gives_no_negative_radius() {
        let samples = ring(Point2::origin(), 0.020, 0.005, 5000.0, &[2.7, 8.1], 0.0);
        assert!(matches!(
            fit_ring_gauge(&samples, 0.010),
            Err(GaugeFitError::Unphysical { .. })
        ));
    }
}

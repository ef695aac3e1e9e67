//! Identifying the contact stiffness online, from the force's response to the tool's own
//! motion into the wall: what radius compensation needs to take the deflection out of the
//! measured path (contact = p + (r − |F|/k)·n̂), and what a real rig never knows exactly.
//!
//! Along a stretch of wall whose normal n̂ holds still, the measured normal force and the
//! measured tool centre p obey F·n̂ = k·d + b + c·s + q·s², with d = −p·n̂ the tool's depth
//! toward the wall, s = p·t̂ its place along it, and b, c, q the stretch's own wall line
//! (its offset, a normal known only to a degree, a slight curvature). The stiffness k is
//! shared by every stretch; the rest belongs to each. The estimate is the exact least-squares
//! fit of that model over the stretches seen so far, k̂ = ΣS_dF / ΣS_dd with S the sums of
//! each stretch after its wall line is projected out, and its standard error is
//! σ̂ / √ΣS_dd.
//!
//! What would bias it is kept out:
//! - **corners**: a stretch ends where the wall normal turns more than
//!   [`StiffnessConfig::max_turn_rad`] from its start, and a corner's two-wall contact never
//!   enters one;
//! - **sliding**: the force is projected on the controller's wall normal, which friction
//!   compensation turns off the force's direction, so friction along the wall is not counted;
//! - **the sensor's resolution**: a stretch counts only once its force has spanned
//!   [`StiffnessConfig::min_span_fraction`] of the set point. The tool's steady wander along a
//!   wall is a few µm, a fraction of one count of a 0.01 kgf sensor (20 µm at 5 N/mm): the
//!   quantised reading barely moves with it, and a fit over it reads k far too low. Loading
//!   the contact from the threshold to the set point spans fifty counts.
//!
//! The tracking law loads the first contact straight into the wall at a bounded rate while
//! the estimate is unsure ([`StiffnessConfig::loading_speed_m_s`]), so that the rise gives
//! a hundred samples instead of the two or three of a fast approach, with nothing sliding.

use nalgebra::{Matrix3, Point2, Vector2, Vector3};

use super::error::{ConfigError, check};

/// Metres per millimetre.
const M_PER_MM: f64 = 1e-3;

/// A stretch's slope along the wall joins the fit once the tool's places along it spread
/// (standard deviation) by this much, m.
const MIN_SLOPE_TRAVEL_M: f64 = 0.1e-3;

/// A stretch's curvature joins the fit once the places along it spread by this much, m.
const MIN_CURVATURE_TRAVEL_M: f64 = 1e-3;

/// Where radius compensation takes the contact stiffness from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StiffnessSource {
    /// The stiffness the rig believes (its calibration).
    #[default]
    Believed,
    /// The stiffness identified online, once sure; the believed one otherwise.
    Estimated,
}

impl StiffnessSource {
    /// The name scenarios and reports use: `believed`, `estimated`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Believed => "believed",
            Self::Estimated => "estimated",
        }
    }
}

/// Parameters of the online stiffness identification.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StiffnessConfig {
    /// Whether the compensation uses the estimate. Default believed.
    pub source: StiffnessSource,
    /// A stretch of wall ends where the wall normal has turned this far from its first
    /// sample, rad. Default 25°: the normal friction compensation finds swings by up to
    /// atan μ while the first slide starts, and a corner turns it by far more.
    pub max_turn_rad: f64,
    /// …or where the tool has moved this far along it, m. Default 2 mm: over it the
    /// stretch's curvature term holds any wall the tool can follow.
    pub max_stretch_travel_m: f64,
    /// Samples below this normal force are left out, as a fraction of the set point: a light
    /// touch gives the normal's direction poorly. Default 0.3.
    pub min_force_fraction: f64,
    /// A stretch counts once its normal force has spanned this fraction of the set point.
    /// Default 0.5.
    pub min_span_fraction: f64,
    /// The estimate is sure once its standard error is at most this fraction of k̂.
    /// Default 0.01.
    pub sure_relative_error: f64,
    /// …and at least this many samples are behind it. Default 10.
    pub min_samples: usize,
    /// While unsure, the law moves toward the wall no faster than this, and does not feed
    /// along it, until contact first settles, m/s: the contact loads gradually and the rise
    /// gives the estimate tens of samples. Default 1 mm/s: 5 N/s on a 5 N/mm contact, the
    /// paper's 0.55 kgf in about a second, a hundred samples at 100 Hz.
    pub loading_speed_m_s: f64,
}

impl Default for StiffnessConfig {
    fn default() -> Self {
        Self {
            source: StiffnessSource::Believed,
            max_turn_rad: 25f64.to_radians(),
            max_stretch_travel_m: 0.002,
            min_force_fraction: 0.3,
            min_span_fraction: 0.5,
            sure_relative_error: 0.01,
            min_samples: 10,
            loading_speed_m_s: 0.001,
        }
    }
}

impl StiffnessConfig {
    pub(crate) fn validate(&self) -> Result<(), ConfigError> {
        let positive = |v: f64| v > 0.0;
        check(
            "stiffness.max_turn_rad",
            self.max_turn_rad,
            |v| v > 0.0 && v < std::f64::consts::FRAC_PI_2,
            "must be in (0, π/2)",
        )?;
        check(
            "stiffness.max_stretch_travel_m",
            self.max_stretch_travel_m,
            positive,
            "must be > 0",
        )?;
        check(
            "stiffness.min_force_fraction",
            self.min_force_fraction,
            |v| (0.0..1.0).contains(&v),
            "must be in [0, 1)",
        )?;
        check(
            "stiffness.min_span_fraction",
            self.min_span_fraction,
            positive,
            "must be > 0",
        )?;
        check(
            "stiffness.sure_relative_error",
            self.sure_relative_error,
            positive,
            "must be > 0",
        )?;
        check(
            "stiffness.min_samples",
            self.min_samples as f64,
            |v| v >= 3.0,
            "must be >= 3",
        )?;
        check(
            "stiffness.loading_speed_m_s",
            self.loading_speed_m_s,
            positive,
            "must be > 0",
        )?;
        Ok(())
    }
}

/// The stiffness estimate and how sure it is (the default: nothing identified yet).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StiffnessEstimate {
    /// k̂, N/m, or `None` before any stretch has counted.
    pub stiffness_n_per_m: Option<f64>,
    /// Standard error of k̂, N/m, or `None` before the fit has residual degrees of freedom.
    pub std_error_n_per_m: Option<f64>,
    /// Samples behind k̂.
    pub samples: usize,
    /// Whether k̂ is sure: it has been, at or before this period, and stays so.
    pub sure: bool,
}

impl StiffnessEstimate {
    /// The stiffness radius compensation should use, N/m, given the believed one and, when
    /// its calibration states it (a qualification), its standard error: the believed one
    /// while k̂ is not sure; once it is, k̂ alone against a belief of unstated quality, or
    /// else the two weighted by their inverse variances (k̂'s standard error its own), so
    /// that a qualification a hundred times surer than the loading is not thrown away.
    pub fn stiffness_to_use(&self, believed_n_per_m: f64, believed_std_error: Option<f64>) -> f64 {
        let (true, Some(k)) = (self.sure, self.stiffness_n_per_m) else {
            return believed_n_per_m;
        };
        match (believed_std_error, self.std_error_n_per_m) {
            // A belief of no stated error, or an estimate exact, stands alone: k̂.
            (None, _) => k,
            (Some(_), Some(se)) if se <= 0.0 => k,
            // A belief exact (a noiseless qualification) stands alone.
            (Some(believed_se), _) if believed_se <= 0.0 => believed_n_per_m,
            (Some(believed_se), Some(se)) => {
                let (w_believed, w_estimate) = (believed_se.powi(-2), se.powi(-2));
                (believed_n_per_m * w_believed + k * w_estimate) / (w_believed + w_estimate)
            }
            (Some(_), None) => k,
        }
    }
}

/// The least-squares sums of one stretch, in coordinates relative to its first sample (so
/// that µm-sized motions are not lost against metre-sized positions).
#[derive(Debug, Clone, Copy, PartialEq)]
struct StretchSums {
    /// The wall normal at the stretch's first sample (unit, from the wall into the pocket).
    normal_t: Vector2<f64>,
    origin_t: Point2<f64>,
    samples: usize,
    min_force_n: f64,
    max_force_n: f64,
    /// Σ zzᵀ for the nuisance regressors z = (1, s, s²), s in mm (so that the sums are of
    /// one order of magnitude).
    zz: Matrix3<f64>,
    /// Σ z·d, Σ z·F.
    zd: Vector3<f64>,
    zf: Vector3<f64>,
    dd: f64,
    df: f64,
    ff: f64,
}

/// One stretch's sums with its wall line projected out: S_dd, S_dF, S_FF.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Reduced {
    samples: usize,
    nuisance: usize,
    dd: f64,
    df: f64,
    ff: f64,
}

impl std::ops::AddAssign for Reduced {
    fn add_assign(&mut self, other: Self) {
        self.samples += other.samples;
        self.nuisance += other.nuisance;
        self.dd += other.dd;
        self.df += other.df;
        self.ff += other.ff;
    }
}

impl StretchSums {
    fn new(normal_t: Vector2<f64>, origin_t: Point2<f64>) -> Self {
        Self {
            normal_t,
            origin_t,
            samples: 0,
            min_force_n: f64::INFINITY,
            max_force_n: f64::NEG_INFINITY,
            zz: Matrix3::zeros(),
            zd: Vector3::zeros(),
            zf: Vector3::zeros(),
            dd: 0.0,
            df: 0.0,
            ff: 0.0,
        }
    }

    fn add(&mut self, position_t: Point2<f64>, normal_force_n: f64) {
        let offset = position_t - self.origin_t;
        let tangent = Vector2::new(-self.normal_t.y, self.normal_t.x);
        let depth = -offset.dot(&self.normal_t);
        let along_mm = offset.dot(&tangent) / M_PER_MM;
        let z = Vector3::new(1.0, along_mm, along_mm * along_mm);
        self.samples += 1;
        self.min_force_n = self.min_force_n.min(normal_force_n);
        self.max_force_n = self.max_force_n.max(normal_force_n);
        self.zz += z * z.transpose();
        self.zd += z * depth;
        self.zf += z * normal_force_n;
        self.dd += depth * depth;
        self.df += depth * normal_force_n;
        self.ff += normal_force_n * normal_force_n;
    }

    fn span_n(&self) -> f64 {
        self.max_force_n - self.min_force_n
    }

    /// The sums with the stretch's wall line projected out: its offset always; its slope
    /// once the tool has moved along the wall by more than [`MIN_SLOPE_TRAVEL_M`] (before,
    /// the slope cannot be told from the depth); its curvature once it has moved by more
    /// than [`MIN_CURVATURE_TRAVEL_M`].
    fn reduced(&self) -> Reduced {
        let n = self.samples as f64;
        let mean_s = self.zz[(0, 1)] / n;
        let spread_s = (self.zz[(1, 1)] / n - mean_s * mean_s).max(0.0).sqrt() * M_PER_MM;
        let nuisance = if spread_s >= MIN_CURVATURE_TRAVEL_M && self.samples >= 8 {
            3
        } else if spread_s >= MIN_SLOPE_TRAVEL_M && self.samples >= 5 {
            2
        } else {
            1
        };
        // The unused regressors are padded with the identity, so that their part of the
        // solution is zero and the used block is solved exactly, in fixed-size arithmetic.
        let used = |i: usize| i < nuisance;
        let zz = Matrix3::from_fn(|i, j| match (used(i), used(j)) {
            (true, true) => self.zz[(i, j)],
            _ if i == j => 1.0,
            _ => 0.0,
        });
        let zd = Vector3::from_fn(|i, _| if used(i) { self.zd[i] } else { 0.0 });
        let zf = Vector3::from_fn(|i, _| if used(i) { self.zf[i] } else { 0.0 });
        let Some(cholesky) = zz.cholesky() else {
            return self.offset_only();
        };
        let (a, b) = (cholesky.solve(&zd), cholesky.solve(&zf));
        Reduced {
            samples: self.samples,
            nuisance,
            dd: self.dd - zd.dot(&a),
            df: self.df - zd.dot(&b),
            ff: self.ff - zf.dot(&b),
        }
    }

    /// The sums with only the mean projected out.
    fn offset_only(&self) -> Reduced {
        let n = self.samples as f64;
        let (sd, sf) = (self.zd[0], self.zf[0]);
        Reduced {
            samples: self.samples,
            nuisance: 1,
            dd: self.dd - sd * sd / n,
            df: self.df - sd * sf / n,
            ff: self.ff - sf * sf / n,
        }
    }
}

/// The online stiffness estimator: stretches of steady wall, pooled.
#[derive(Debug, Clone, PartialEq)]
pub struct StiffnessEstimator {
    config: StiffnessConfig,
    setpoint_n: f64,
    closed: Reduced,
    current: Option<StretchSums>,
    sure: bool,
}

impl StiffnessEstimator {
    /// An estimator for a law holding `setpoint_n` (N), with `config`.
    pub fn new(config: StiffnessConfig, setpoint_n: f64) -> Self {
        Self {
            config,
            setpoint_n,
            closed: Reduced::default(),
            current: None,
            sure: false,
        }
    }

    /// Feeds one period in contact: the measured tool centre (m, task plane), the measured
    /// in-plane force (N) and the wall normal the law uses (unit, from the wall into the
    /// pocket). The force counts along the stretch's normal, the law's at the stretch's first
    /// sample (where the contact is fresh and nothing slides yet).
    pub fn update(
        &mut self,
        position_t: Point2<f64>,
        force_t: Vector2<f64>,
        wall_normal_t: Vector2<f64>,
    ) {
        let along_normal_n = force_t.dot(&wall_normal_t);
        if along_normal_n.is_nan()
            || along_normal_n < self.config.min_force_fraction * self.setpoint_n
        {
            self.end_stretch();
            return;
        }
        let ended = self.current.as_ref().is_some_and(|s| {
            let tangent = Vector2::new(-s.normal_t.y, s.normal_t.x);
            s.normal_t.dot(&wall_normal_t) < self.config.max_turn_rad.cos()
                || (position_t - s.origin_t).dot(&tangent).abs() > self.config.max_stretch_travel_m
        });
        if ended {
            self.end_stretch();
        }
        let stretch = self
            .current
            .get_or_insert_with(|| StretchSums::new(wall_normal_t, position_t));
        let along_normal_n = force_t.dot(&stretch.normal_t);
        stretch.add(position_t, along_normal_n);
        let estimate = self.estimate();
        if let (Some(k), Some(se)) = (estimate.stiffness_n_per_m, estimate.std_error_n_per_m)
            && estimate.samples >= self.config.min_samples
            && k > 0.0
            && se <= self.config.sure_relative_error * k
        {
            self.sure = true;
        }
    }

    /// Ends the stretch in progress (contact lost, or a corner): the next sample starts a new
    /// one.
    pub fn end_stretch(&mut self) {
        if let Some(stretch) = self.current.take()
            && self.counts(&stretch)
        {
            self.closed += stretch.reduced();
        }
    }

    /// Whether the estimate is sure (and will stay so).
    pub fn is_sure(&self) -> bool {
        self.sure
    }

    /// The estimate from every stretch that counts, the one in progress included.
    pub fn estimate(&self) -> StiffnessEstimate {
        let mut pooled = self.closed;
        if let Some(stretch) = self.current.as_ref().filter(|s| self.counts(s)) {
            pooled += stretch.reduced();
        }
        if pooled.samples == 0 || pooled.dd.is_nan() || pooled.dd <= 0.0 {
            return StiffnessEstimate {
                sure: self.sure,
                ..StiffnessEstimate::default()
            };
        }
        let k = pooled.df / pooled.dd;
        let dof = pooled.samples as f64 - pooled.nuisance as f64 - 1.0;
        let std_error =
            (dof > 0.0).then(|| ((pooled.ff - k * pooled.df).max(0.0) / dof / pooled.dd).sqrt());
        StiffnessEstimate {
            stiffness_n_per_m: Some(k),
            std_error_n_per_m: std_error,
            samples: pooled.samples,
            sure: self.sure,
        }
    }

    fn counts(&self, stretch: &StretchSums) -> bool {
        stretch.samples >= 3 && stretch.span_n() >= self.config.min_span_fraction * self.setpoint_n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SETPOINT_N: f64 = 5.3937;
    const K: f64 = 5000.0;

    fn estimator() -> StiffnessEstimator {
        StiffnessEstimator::new(StiffnessConfig::default(), SETPOINT_N)
    }

    /// A probe pressed into a straight wall along `normal` (from the wall into the pocket)
    /// at the depth of each force, sliding `along_m` per sample; the force read through a
    /// quantiser of `count_n`.
    fn press(
        estimator: &mut StiffnessEstimator,
        normal: Vector2<f64>,
        forces: impl Iterator<Item = f64>,
        along_m: f64,
        count_n: f64,
    ) {
        let tangent = Vector2::new(-normal.y, normal.x);
        for (i, force) in forces.enumerate() {
            let position =
                Point2::new(0.4, 0.1) - normal * (force / K) + tangent * along_m * i as f64;
            let read = (force / count_n).round() * count_n;
            estimator.update(position, normal * read, normal);
        }
    }

    fn rise(samples: usize) -> impl Iterator<Item = f64> {
        (0..samples).map(move |i| SETPOINT_N * (0.3 + 0.7 * i as f64 / (samples - 1) as f64))
    }

    #[test]
    fn a_rise_on_a_straight_wall_gives_the_stiffness_through_the_sensors_counts() {
        let mut e = estimator();
        let normal = Vector2::new(0.6, 0.8);
        press(&mut e, normal, rise(80), 1e-6, 0.098);
        let estimate = e.estimate();
        let k = estimate.stiffness_n_per_m.unwrap();
        assert!((k - K).abs() < 0.01 * K, "{estimate:?}");
        assert!(estimate.sure, "{estimate:?}");
        assert_eq!(estimate.samples, 80);
    }

    #[test]
    fn steady_wander_below_a_count_never_counts() {
        // Twenty µm of wander at 5 N/mm is 0.1 N: a stretch that never spans half the set
        // point gives no estimate at all rather than a low one.
        let mut e = estimator();
        let wander = (0..500).map(|i| SETPOINT_N + 0.05 * ((i as f64) * 0.7).sin());
        press(&mut e, Vector2::new(0.0, 1.0), wander, 1e-4, 0.098);
        assert_eq!(e.estimate().stiffness_n_per_m, None);
        assert!(!e.is_sure());
    }

    #[test]
    fn a_corner_ends_the_stretch_and_neither_wall_biases_the_other() {
        // Two rises on walls 90° apart, each with its own offset: pooled, one k.
        let mut e = estimator();
        press(&mut e, Vector2::new(0.0, 1.0), rise(40), 0.0, 1e-9);
        press(&mut e, Vector2::new(-1.0, 0.0), rise(40), 0.0, 1e-9);
        let k = e.estimate().stiffness_n_per_m.unwrap();
        assert!((k - K).abs() < 1e-6 * K, "{k}");
        assert_eq!(e.estimate().samples, 80);
    }

    #[test]
    fn a_sure_estimate_is_weighted_with_a_qualified_belief_by_inverse_variance() {
        let estimate = StiffnessEstimate {
            stiffness_n_per_m: Some(4900.0),
            std_error_n_per_m: Some(30.0),
            samples: 100,
            sure: true,
        };
        assert_eq!(estimate.stiffness_to_use(5000.0, None), 4900.0);
        // Weights 1/10² and 1/30²: 9 parts the belief, 1 part the estimate.
        let fused = estimate.stiffness_to_use(5000.0, Some(10.0));
        assert!((fused - 4990.0).abs() < 1e-9, "{fused}");
        assert_eq!(
            estimate.stiffness_to_use(5000.0, Some(0.0)),
            5000.0,
            "an exact belief"
        );
        let unsure = StiffnessEstimate {
            sure: false,
            ..estimate
        };
        assert_eq!(unsure.stiffness_to_use(5000.0, Some(10.0)), 5000.0);
    }
}

//! The contour's orientation and curvature, estimated online from the turning of the measured
//! wall normal along the travelled arc: a Kalman filter in arc length, after De Schutter and
//! Bruyninckx's model-based contour following (the contour's orientation and curvature as
//! states, the measured normal as the observation).
//!
//! State x = [θ, κ]: θ the wall normal's angle in the task plane (rad, unwrapped, so it runs
//! past ±π round a whole loop), κ = dθ/ds its curvature (1/m, signed: positive when the normal
//! turns counter-clockwise as the tool travels). Between two periods the tool travels an arc
//! Δs and the normal turns by κ·Δs; κ itself walks randomly along the arc with intensity q
//! (σ_κ grows as √(q·s)), which lets it follow a straight wall into an arc:
//!
//! ```text
//! predict: θ ← θ + κ·Δs,   P ← F P Fᵀ + q·[[Δs³/3, Δs²/2], [Δs²/2, Δs]],   F = [[1, Δs], [0, 1]]
//! update:  z = the measured normal's angle, unwrapped onto θ;  R = σ_θ²;  H = [1, 0]
//! ```

use nalgebra::{Matrix2, Vector2};

use super::error::{ConfigError, check};

/// The filter's parameters, SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContourEstimatorConfig {
    /// Standard deviation of the measured normal's angle, rad (> 0): the force sensor's
    /// noise and quantisation over the contact force (1° at 5 N for a 0.01 kgf count).
    pub angle_noise_rad: f64,
    /// Intensity q of the curvature's random walk along the arc, 1/m³ (> 0): how fast the
    /// estimate may follow the curvature changing, σ_κ growing as √(q·s).
    pub curvature_walk_per_m3: f64,
    /// The tightest bend the filter starts out allowing, m (> 0): the first curvature's
    /// standard deviation is 1 / this.
    pub min_radius_m: f64,
}

impl Default for ContourEstimatorConfig {
    /// 1° of angle noise; q = 4·10⁵ /m³ (over 1 mm of arc σ_κ grows by 20 /m, a 50 mm
    /// radius); bends down to 2 mm.
    fn default() -> Self {
        Self {
            angle_noise_rad: 1f64.to_radians(),
            curvature_walk_per_m3: 4.0e5,
            min_radius_m: 0.002,
        }
    }
}

impl ContourEstimatorConfig {
    pub(crate) fn validate(&self) -> Result<(), ConfigError> {
        let positive = |v: f64| v > 0.0;
        check(
            "curvature.angle_noise",
            self.angle_noise_rad,
            positive,
            "must be > 0",
        )?;
        check(
            "curvature.curvature_walk",
            self.curvature_walk_per_m3,
            positive,
            "must be > 0",
        )?;
        check(
            "curvature.min_radius",
            self.min_radius_m,
            positive,
            "must be > 0",
        )?;
        Ok(())
    }
}

/// What the filter believes of the contour at the tool.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContourEstimate {
    /// The wall normal's angle in the task plane, rad (unwrapped).
    pub angle_rad: f64,
    /// The angle's standard deviation, rad.
    pub angle_std_rad: f64,
    /// The curvature dθ/ds, 1/m (positive: the normal turns counter-clockwise along the
    /// travel).
    pub curvature_per_m: f64,
    /// The curvature's standard deviation, 1/m.
    pub curvature_std_per_m: f64,
}

/// The Kalman filter of the contour's orientation and curvature.
#[derive(Debug, Clone, PartialEq)]
pub struct ContourEstimator {
    config: ContourEstimatorConfig,
    /// [θ, κ], or `None` before the first normal of a contact.
    state: Option<Vector2<f64>>,
    covariance: Matrix2<f64>,
}

impl ContourEstimator {
    /// A filter with `config`, knowing nothing yet.
    pub fn new(config: ContourEstimatorConfig) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self {
            config,
            state: None,
            covariance: Matrix2::zeros(),
        })
    }

    /// The filter's parameters.
    pub fn config(&self) -> &ContourEstimatorConfig {
        &self.config
    }

    /// The estimate, if a normal has been measured since the contact began.
    pub fn estimate(&self) -> Option<ContourEstimate> {
        self.state.map(|x| ContourEstimate {
            angle_rad: x.x,
            angle_std_rad: self.covariance[(0, 0)].max(0.0).sqrt(),
            curvature_per_m: x.y,
            curvature_std_per_m: self.covariance[(1, 1)].max(0.0).sqrt(),
        })
    }

    /// Takes the wall normal measured this period (unit or not, task plane) after the tool
    /// travelled `arc_m` since the last one, and returns the estimate.
    pub fn update(&mut self, normal_t: Vector2<f64>, arc_m: f64) -> Option<ContourEstimate> {
        if normal_t.norm_squared() == 0.0 || !normal_t.iter().all(|v| v.is_finite()) {
            return self.estimate();
        }
        let measured = normal_t.y.atan2(normal_t.x);
        let r = self.config.angle_noise_rad.powi(2);
        let Some(x) = self.state else {
            self.state = Some(Vector2::new(measured, 0.0));
            self.covariance = Matrix2::new(r, 0.0, 0.0, self.config.min_radius_m.powi(-2));
            return self.estimate();
        };
        let ds = arc_m.max(0.0);
        let f = Matrix2::new(1.0, ds, 0.0, 1.0);
        let q = self.config.curvature_walk_per_m3;
        let noise = Matrix2::new(
            q * ds.powi(3) / 3.0,
            q * ds.powi(2) / 2.0,
            q * ds.powi(2) / 2.0,
            q * ds,
        );
        let predicted = f * x;
        let p = f * self.covariance * f.transpose() + noise;
        // The measured angle taken onto the branch nearest the prediction.
        let innovation = wrap(measured - predicted.x);
        let s = p[(0, 0)] + r;
        let gain = Vector2::new(p[(0, 0)], p[(1, 0)]) / s;
        self.state = Some(predicted + gain * innovation);
        // Joseph form, which keeps the covariance symmetric and positive.
        let i_kh = Matrix2::identity() - Matrix2::new(gain.x, 0.0, gain.y, 0.0);
        self.covariance = i_kh * p * i_kh.transpose() + gain * gain.transpose() * r;
        self.estimate()
    }

    /// Forgets the contour: the contact was lost, and the wall met again may be another.
    pub fn reset(&mut self) {
        self.state = None;
    }
}

/// `angle` brought into (−π, π].
fn wrap(angle: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let wrapped = angle - tau * (angle / tau).round();
    if wrapped <= -std::f64::consts::PI {
        wrapped + tau
    } else {
        wrapped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic, zero-mean pseudo-noise of standard deviation `sd` (a 64-bit LCG's
    /// uniform draws, scaled): no random crate in the controller.
    struct Noise(u64, f64);

    impl Noise {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let u = (self.0 >> 11) as f64 / (1u64 << 53) as f64;
            (u - 0.5) * 12f64.sqrt() * self.1
        }
    }

    /// The normals of a tool travelling `ds` a period for `periods` along an arc of
    /// curvature `kappa` (straight if 0), from the angle `start`, each with noise.
    fn track(
        estimator: &mut ContourEstimator,
        start: f64,
        kappa: f64,
        ds: f64,
        periods: usize,
        noise: &mut Noise,
    ) -> ContourEstimate {
        let mut angle = start;
        let mut last = None;
        for _ in 0..periods {
            let measured = angle + noise.next();
            last = estimator.update(Vector2::new(measured.cos(), measured.sin()), ds);
            angle += kappa * ds;
        }
        last.unwrap()
    }

    #[test]
    fn on_an_arc_the_curvature_converges_on_one_over_its_radius() {
        // 0.3 mm a period (30 mm/s at 100 Hz) along arcs of 15 mm and 30 mm, both ways,
        // without noise: after 40 mm of arc the estimate is 1/R to a part in a thousand.
        for (radius, sign) in [(0.015, 1.0), (0.015, -1.0), (0.030, 1.0)] {
            let mut estimator = ContourEstimator::new(ContourEstimatorConfig::default()).unwrap();
            let mut noise = Noise(7, 0.0);
            let kappa = sign / radius;
            let estimate = track(&mut estimator, 0.4, kappa, 0.0003, 134, &mut noise);
            assert!(
                (estimate.curvature_per_m - kappa).abs() <= 1e-3 * kappa.abs(),
                "R {radius}: κ̂ = {} against {kappa}",
                estimate.curvature_per_m
            );
        }
    }

    #[test]
    fn with_noise_the_error_is_what_the_filter_says_it_is() {
        // 1° of angle noise on a straight wall, then round a 10 mm arc: at each period after
        // the first 30 (and but the 30 where the arc begins), the curvature's and the
        // angle's errors are within 2 σ̂ at least 90 % of the time (95 % for a consistent
        // filter), and the angle's σ̂ is below the noise it filters.
        let mut estimator = ContourEstimator::new(ContourEstimatorConfig::default()).unwrap();
        let mut noise = Noise(3, 1f64.to_radians());
        let (mut within, mut angle_within, mut checked) = (0, 0, 0);
        let mut angle = -2.0;
        for i in 0..600 {
            let kappa = if i < 300 { 0.0 } else { 100.0 };
            let measured = angle + noise.next();
            let e = estimator
                .update(Vector2::new(measured.cos(), measured.sin()), 0.0003)
                .unwrap();
            if i >= 30 && !(300..330).contains(&i) {
                checked += 1;
                if (e.curvature_per_m - kappa).abs() <= 2.0 * e.curvature_std_per_m {
                    within += 1;
                }
                if (e.angle_rad - angle).abs() <= 2.0 * e.angle_std_rad {
                    angle_within += 1;
                }
                assert!(e.angle_std_rad < 1f64.to_radians(), "{i}: {e:?}");
            }
            angle += kappa * 0.0003;
        }
        assert!(
            within * 10 >= checked * 9,
            "κ: {within} of {checked} within 2σ̂"
        );
        assert!(
            angle_within * 10 >= checked * 9,
            "θ: {angle_within} of {checked} within 2σ̂"
        );
    }

    #[test]
    fn an_arc_that_begins_is_followed_within_a_few_millimetres() {
        // Without noise, from 30 mm of straight wall into a 10 mm arc: within 10 % of
        // 100 /m after 3 mm of the arc.
        let mut estimator = ContourEstimator::new(ContourEstimatorConfig::default()).unwrap();
        let mut noise = Noise(1, 0.0);
        let straight = track(&mut estimator, -2.0, 0.0, 0.0003, 100, &mut noise);
        assert!(straight.curvature_per_m.abs() < 1e-9, "{straight:?}");
        let arc = track(
            &mut estimator,
            straight.angle_rad,
            100.0,
            0.0003,
            10,
            &mut noise,
        );
        assert!((arc.curvature_per_m - 100.0).abs() < 10.0, "{arc:?}");
    }

    #[test]
    fn the_angle_is_unwrapped_round_a_whole_loop() {
        let mut estimator = ContourEstimator::new(ContourEstimatorConfig::default()).unwrap();
        let mut noise = Noise(1, 0.0);
        // Once and a half round a 10 mm circle without noise.
        let radius = 0.01;
        let periods = (3.0 * std::f64::consts::PI * radius / 0.0003) as usize;
        let estimate = track(
            &mut estimator,
            3.0,
            1.0 / radius,
            0.0003,
            periods,
            &mut noise,
        );
        let travelled = 3.0 + (periods - 1) as f64 * 0.0003 / radius;
        assert!(
            (estimate.angle_rad - travelled).abs() < 1e-3,
            "{estimate:?}"
        );
        assert!((estimate.curvature_per_m - 100.0).abs() < 0.1);
        assert_eq!(
            wrap(3.5 * std::f64::consts::PI),
            -0.5 * std::f64::consts::PI
        );
        assert_eq!(wrap(-std::f64::consts::PI), std::f64::consts::PI);
    }

    #[test]
    fn bad_parameters_are_refused_naming_them() {
        let bad = ContourEstimatorConfig {
            min_radius_m: 0.0,
            ..ContourEstimatorConfig::default()
        };
        let error = ContourEstimator::new(bad).unwrap_err();
        assert!(
            error.to_string().contains("curvature.min_radius"),
            "{error}"
        );
    }
}

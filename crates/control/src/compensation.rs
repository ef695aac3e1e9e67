//! Radius compensation (tool path → workpiece path) and the filter that rejects improper
//! samples before it, as in the paper.

use std::collections::VecDeque;

use nalgebra::{Point2, Vector2};

use super::direction::TravelDirection;
use super::error::{ConfigError, check};
use super::path_smoothing::PathSmoothing;
use super::stiffness::{StiffnessEstimate, StiffnessSource};

/// One recorded sample of a tracking run, in the task plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactSample {
    /// Tool-centre position, m.
    pub tool_centre_t: Point2<f64>,
    /// Measured in-plane force on the tool (from the wall into the pocket), N.
    pub force_t: Vector2<f64>,
    /// The wall normal the controller found with friction compensation (unit, from the
    /// wall into the pocket), or `None`: the normal is then the force's direction.
    pub wall_normal_t: Option<Vector2<f64>>,
}

impl ContactSample {
    /// The unit contact normal, pointing from the tool centre into the wall: −F/|F|, or
    /// minus the controller's wall normal when there is one; `None` without force.
    pub fn contact_normal(&self) -> Option<Vector2<f64>> {
        let magnitude = self.force_t.norm();
        if !(magnitude > 0.0 && magnitude.is_finite()) {
            return None;
        }
        Some(match self.wall_normal_t {
            Some(normal) => -normal,
            None => -self.force_t / magnitude,
        })
    }
}

/// Radius compensation: the wall point a sample touched, from the measured tool-centre
/// position and the force.
///
/// contact = p + (r − c·|F|)·n̂, with p the measured tool centre, n̂ = −F/|F| the contact
/// normal, r the probe radius and c the calibrated compliance between the measured position
/// and the contact: a compliant element of stiffness k (a sensor flexure, a soft tool) lets
/// the measured position sit |F|/k closer to the wall than the probe's true centre.
///
/// With the controller's own wall normal (friction compensation) the force no longer points
/// along the normal, and the compliance moves the probe along the whole force: contact =
/// p + c·F + r·n̂, the probe's centre p + c·F pushed out to the wall along the normal. Both
/// are contact = q̂ + r·n̂ with q̂ = p + c·F the probe's centre ([`Self::probe_centre`]),
/// which [`PathSmoothing`] may smooth over a stretch before the radius is added
/// ([`Self::contact_points`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadiusCompensation {
    /// Probe radius r, m.
    pub tool_radius_m: f64,
    /// Compliance c between the measured position and the contact, m/N (1/k; 0 when rigid).
    pub compliance_m_per_n: f64,
    /// Where the normal of each sample comes from.
    pub normal: NormalSource,
    /// Where the compliance comes from: the believed one above, or the run's identified
    /// stiffness once sure ([`Self::with_identified_stiffness`]).
    pub stiffness: StiffnessSource,
    /// The believed stiffness's standard error, N/m, when its calibration states one (a
    /// qualification); `None` otherwise.
    pub stiffness_std_error_n_per_m: Option<f64>,
    /// How the probe centres of the kept samples are smoothed before the radius is added
    /// ([`PathSmoothing::NONE`]: each sample on its own, the paper's).
    pub path_smoothing: PathSmoothing,
}

/// Where radius compensation takes each sample's wall normal from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NormalSource {
    /// The force's direction (the paper's: no friction compensation).
    Force,
    /// The normal the controller used in that period (`velocity` compensation).
    Controller,
    /// The force turned by the friction the run identified (its final μ̂): the path is
    /// rebuilt after the run, as the paper does, so every sample gets the estimate the
    /// whole slide gave, including those before the estimate was sure enough to steer with.
    IdentifiedFriction {
        /// The run's travel direction (which way the force leans).
        direction: TravelDirection,
    },
}

impl RadiusCompensation {
    /// The compensation a run's path is rebuilt with, given the stiffness the run identified
    /// (its final estimate): with [`StiffnessSource::Estimated`], once k̂ is sure, the
    /// stiffness [`StiffnessEstimate::stiffness_to_use`] gives (k̂, or k̂ and a qualified
    /// belief weighted by their variances) in place of the believed one; otherwise, and
    /// while k̂ is not sure, unchanged. Like the identified friction, the path is rebuilt
    /// after the run, so every sample gets the estimate the whole run gave.
    pub fn with_identified_stiffness(&self, estimate: &StiffnessEstimate) -> Self {
        match self.stiffness {
            StiffnessSource::Believed => *self,
            StiffnessSource::Estimated => Self {
                compliance_m_per_n: 1.0
                    / estimate.stiffness_to_use(
                        1.0 / self.compliance_m_per_n,
                        self.stiffness_std_error_n_per_m,
                    ),
                ..*self
            },
        }
    }

    /// The compensated workpiece point of `sample`, or `None` without force.
    pub fn contact_point(&self, sample: &ContactSample) -> Option<Point2<f64>> {
        let normal = sample.contact_normal()?;
        Some(match sample.wall_normal_t {
            None => {
                let reach = self.tool_radius_m - self.compliance_m_per_n * sample.force_t.norm();
                sample.tool_centre_t + normal * reach
            }
            Some(_) => {
                sample.tool_centre_t
                    + sample.force_t * self.compliance_m_per_n
                    + normal * self.tool_radius_m
            }
        })
    }

    /// Where the probe's centre was in `sample`, task plane, m, or `None` without force: the
    /// measured tool centre moved by the flexure's deflection, q̂ = p + c·F.
    pub fn probe_centre(&self, sample: &ContactSample) -> Option<Point2<f64>> {
        sample.contact_normal()?;
        Some(sample.tool_centre_t + sample.force_t * self.compliance_m_per_n)
    }

    /// The compensated points of a run's samples (`None` without force), with
    /// [`Self::path_smoothing`]: the kept samples' probe centres smoothed over their stretch,
    /// each then pushed out to the wall by the radius along its own normal. Without smoothing,
    /// each sample's [`Self::contact_point`]. `times_s` (s, ascending), `samples` and `kept`
    /// (the rejection filter's verdicts) are one entry per sample.
    ///
    /// # Panics
    ///
    /// If the three slices differ in length.
    pub fn contact_points(
        &self,
        times_s: &[f64],
        samples: &[ContactSample],
        kept: &[bool],
    ) -> Vec<Option<Point2<f64>>> {
        if self.path_smoothing == PathSmoothing::NONE {
            return samples.iter().map(|s| self.contact_point(s)).collect();
        }
        let centres: Vec<Option<Point2<f64>>> =
            samples.iter().map(|s| self.probe_centre(s)).collect();
        let known: Vec<Vector2<f64>> = centres
            .iter()
            .map(|centre| centre.map_or(Vector2::zeros(), |c| c.coords))
            .collect();
        let smoothed = self.path_smoothing.smooth(times_s, &known, kept);
        samples
            .iter()
            .zip(centres.iter().zip(&smoothed))
            .map(|(sample, (centre, smoothed))| {
                centre
                    .and(sample.contact_normal())
                    .map(|normal| Point2::from(*smoothed) + normal * self.tool_radius_m)
            })
            .collect()
    }
}

/// Why the filter rejected a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RejectReason {
    /// The force was below the contact threshold: no wall to compensate toward.
    NoContact,
    /// The normal turned faster than any contour the tool can follow allows for the distance
    /// travelled (e.g. wedged in a sharp corner, or a glitch), and the samples after it do not
    /// confirm the new direction.
    NormalJump,
    /// The tool moved backward along the travel direction.
    BackwardStep,
    /// The first sample in contact, not confirmed by the samples after it.
    Unconfirmed,
    /// Before the tool first slid, with the normal found from the identified friction:
    /// while the probe sticks, the flexure's shear builds up and the force leans by less than
    /// atan μ̂, by an angle the force alone does not tell, so the normal is not known.
    BeforeSliding,
}

impl RejectReason {
    /// Short name for traces.
    pub fn name(self) -> &'static str {
        match self {
            Self::NoContact => "no_contact",
            Self::NormalJump => "normal_jump",
            Self::BackwardStep => "backward_step",
            Self::Unconfirmed => "unconfirmed",
            Self::BeforeSliding => "before_sliding",
        }
    }
}

/// The filter's decision on one sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Kept, unchanged.
    Kept,
    /// Rejected, with the reason.
    Rejected(RejectReason),
}

/// Parameters of the rejection filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RejectionFilterConfig {
    /// Travel direction of the run (to tell forward from backward).
    pub direction: TravelDirection,
    /// Samples with less in-plane force are not in contact, N. Default 0.5 N.
    pub contact_threshold_n: f64,
    /// Smallest radius of curvature of the tool-centre path the filter believes, m: between
    /// two samples a distance d apart the normal may turn by at most
    /// d / `min_path_radius_m` + `angle_tolerance_rad`. Default 2 mm.
    pub min_path_radius_m: f64,
    /// Allowance for sensor noise on the normal's direction, rad. Default 2°.
    pub angle_tolerance_rad: f64,
    /// Allowed backward motion along the travel direction, m. Default 0.05 mm.
    pub backward_tolerance_m: f64,
    /// A sample that breaks with the last kept one starts a new stretch if this many
    /// following samples confirm it, each consistent with the one before. Default 3.
    pub confirm_samples: usize,
}

impl Default for RejectionFilterConfig {
    fn default() -> Self {
        Self {
            direction: TravelDirection::CounterClockwise,
            contact_threshold_n: 0.5,
            min_path_radius_m: 0.002,
            angle_tolerance_rad: 2f64.to_radians(),
            backward_tolerance_m: 0.05e-3,
            confirm_samples: 3,
        }
    }
}

/// What the filter decided, sample by sample, with the counts.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct FilterReport {
    /// One verdict per input sample, in order.
    pub verdicts: Vec<Verdict>,
    /// Samples kept.
    pub kept: usize,
    /// Samples rejected for no contact.
    pub no_contact: usize,
    /// Samples rejected for a normal jump.
    pub normal_jump: usize,
    /// Samples rejected for a backward step.
    pub backward_step: usize,
    /// First contact samples rejected as unconfirmed.
    pub unconfirmed: usize,
    /// Samples rejected as before the tool first slid.
    pub before_sliding: usize,
}

impl FilterReport {
    /// Samples rejected for any reason.
    pub fn rejected(&self) -> usize {
        self.no_contact
            + self.normal_jump
            + self.backward_step
            + self.unconfirmed
            + self.before_sliding
    }

    /// This report (of the samples after the first `count`) with those `count` in front,
    /// rejected as [`RejectReason::BeforeSliding`].
    pub fn after_unslid(mut self, count: usize) -> Self {
        let unslid = std::iter::repeat_n(Verdict::Rejected(RejectReason::BeforeSliding), count);
        self.verdicts = unslid.chain(self.verdicts).collect();
        self.before_sliding += count;
        self
    }
}

/// Rejects improper samples without changing the ones it keeps.
///
/// A sample in contact is kept when it is geometrically consistent with the last kept
/// sample and with the kept sample `confirm_samples` before that in the same stretch: its
/// normal has not turned more than the distance between them allows, and it is not behind
/// them along the travel direction. A sample that breaks with them is still kept, and starts
/// a new stretch, if the next `confirm_samples` samples follow on from it consistently, each
/// with the one before and with it (the tool has left a corner and runs along a new wall);
/// otherwise it is rejected. A backward step is always rejected: the tool must first get
/// ahead of the last kept sample again. An isolated glitch is therefore dropped while every
/// sample around it survives.
///
/// Every comparison spans a few samples, never only neighbours, because the noise allowance
/// is granted once per comparison: in a sharp concave corner the probe touches both walls,
/// and the summed force swings the normal a few degrees per sample while the centre creeps
/// forward — a swing that neighbour-to-neighbour checks let through and that puts the
/// compensated point up to 1.5 mm off the wall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RejectionFilter {
    config: RejectionFilterConfig,
}

impl RejectionFilter {
    /// The filter's parameters.
    pub fn config(&self) -> &RejectionFilterConfig {
        &self.config
    }

    /// Builds the filter, rejecting invalid parameters.
    pub fn new(config: RejectionFilterConfig) -> Result<Self, ConfigError> {
        let positive = |v: f64| v > 0.0;
        check(
            "filter.contact_threshold_n",
            config.contact_threshold_n,
            positive,
            "must be > 0",
        )?;
        check(
            "filter.min_path_radius_m",
            config.min_path_radius_m,
            positive,
            "must be > 0",
        )?;
        check(
            "filter.angle_tolerance_rad",
            config.angle_tolerance_rad,
            |v| v >= 0.0,
            "must be >= 0",
        )?;
        check(
            "filter.backward_tolerance_m",
            config.backward_tolerance_m,
            |v| v >= 0.0,
            "must be >= 0",
        )?;
        Ok(Self { config })
    }

    /// Judges every sample of a run.
    pub fn apply(&self, samples: &[ContactSample]) -> FilterReport {
        let mut report = FilterReport {
            verdicts: Vec::with_capacity(samples.len()),
            ..FilterReport::default()
        };
        // The kept samples of the current stretch, the last `confirm_samples` + 1 of them.
        let mut stretch: VecDeque<usize> = VecDeque::new();
        for (i, sample) in samples.iter().enumerate() {
            let mut new_stretch = false;
            let verdict = if !self.in_contact(sample) {
                Verdict::Rejected(RejectReason::NoContact)
            } else {
                let against_stretch = stretch.back().map(|&last| {
                    self.inconsistency(&samples[last], sample).or_else(|| {
                        stretch
                            .front()
                            .and_then(|&anchor| self.inconsistency(&samples[anchor], sample))
                    })
                });
                match against_stretch {
                    Some(None) => Verdict::Kept,
                    Some(Some(RejectReason::BackwardStep)) => {
                        Verdict::Rejected(RejectReason::BackwardStep)
                    }
                    _ if self.confirmed(samples, i) => {
                        new_stretch = true;
                        Verdict::Kept
                    }
                    Some(Some(reason)) => Verdict::Rejected(reason),
                    None => Verdict::Rejected(RejectReason::Unconfirmed),
                }
            };
            match verdict {
                Verdict::Kept => {
                    report.kept += 1;
                    if new_stretch {
                        stretch.clear();
                    }
                    stretch.push_back(i);
                    if stretch.len() > self.config.confirm_samples + 1 {
                        stretch.pop_front();
                    }
                }
                Verdict::Rejected(RejectReason::NoContact) => report.no_contact += 1,
                Verdict::Rejected(RejectReason::NormalJump) => report.normal_jump += 1,
                Verdict::Rejected(RejectReason::BackwardStep) => report.backward_step += 1,
                Verdict::Rejected(RejectReason::Unconfirmed) => report.unconfirmed += 1,
                Verdict::Rejected(RejectReason::BeforeSliding) => report.before_sliding += 1,
            }
            report.verdicts.push(verdict);
        }
        report
    }

    fn in_contact(&self, sample: &ContactSample) -> bool {
        sample.force_t.norm() >= self.config.contact_threshold_n
    }

    /// Why `next` cannot follow `previous` on a contour the tool can trace, if it cannot.
    fn inconsistency(
        &self,
        previous: &ContactSample,
        next: &ContactSample,
    ) -> Option<RejectReason> {
        let (Some(n0), Some(n1)) = (previous.contact_normal(), next.contact_normal()) else {
            return Some(RejectReason::NoContact);
        };
        let travel = next.tool_centre_t - previous.tool_centre_t;
        let turned = n0.dot(&n1).clamp(-1.0, 1.0).acos();
        let allowed =
            travel.norm() / self.config.min_path_radius_m + self.config.angle_tolerance_rad;
        if turned > allowed {
            return Some(RejectReason::NormalJump);
        }
        // The contact normal points into the wall; the travel tangent is the wall normal
        // (its opposite) turned for the travel direction.
        let tangent = self.config.direction.tangent(-n0);
        if travel.dot(&tangent) < -self.config.backward_tolerance_m {
            return Some(RejectReason::BackwardStep);
        }
        None
    }

    /// Whether the `confirm_samples` samples after `i` are in contact and each consistent
    /// with the one before and with sample `i`.
    fn confirmed(&self, samples: &[ContactSample], i: usize) -> bool {
        let needed = self.config.confirm_samples;
        let end = i + needed;
        if needed == 0 || end >= samples.len() {
            return needed == 0;
        }
        samples[i..=end].windows(2).all(|pair| {
            self.in_contact(&pair[1])
                && self.inconsistency(&pair[0], &pair[1]).is_none()
                && self.inconsistency(&samples[i], &pair[1]).is_none()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    /// Noise-free samples of a tool of radius r running counter-clockwise inside a circular
    /// wall of radius R centred at `centre`, pressed with force `f`.
    fn circle_run(
        centre: Point2<f64>,
        wall_radius: f64,
        r: f64,
        f: f64,
        n: usize,
    ) -> Vec<ContactSample> {
        (0..n)
            .map(|k| {
                let angle = TAU * k as f64 / n as f64;
                let outward = Vector2::new(angle.cos(), angle.sin());
                ContactSample {
                    tool_centre_t: centre + outward * (wall_radius - r),
                    force_t: -outward * f,
                    wall_normal_t: None,
                }
            })
            .collect()
    }

    /// The compensation of a probe of radius `r` through compliance `c`, the normal from the
    /// force, believed, unsmoothed.
    fn believed(r: f64, c: f64) -> RadiusCompensation {
        RadiusCompensation {
            tool_radius_m: r,
            compliance_m_per_n: c,
            normal: NormalSource::Force,
            stiffness: StiffnessSource::Believed,
            stiffness_std_error_n_per_m: None,
            path_smoothing: PathSmoothing::NONE,
        }
    }

    #[test]
    fn compensation_rebuilds_an_exact_circle() {
        let centre = Point2::new(0.42, -0.03);
        let (wall, r) = (0.030, 0.005);
        let rigid = believed(r, 0.0);
        for sample in circle_run(centre, wall, r, 5.39, 720) {
            let point = rigid.contact_point(&sample).unwrap();
            assert!(((point - centre).norm() - wall).abs() < 1e-9);
        }
    }

    #[test]
    fn compensation_removes_a_known_compliance() {
        // Through a 5 kN/m flexure, the measured centre sits F/k = 1.078 mm deeper than the
        // probe's: a circle of radius R - r + F/k.
        let centre = Point2::new(0.0, 0.0);
        let (wall, r, k, f) = (0.030, 0.005, 5000.0, 5.39);
        let compliant = believed(r, 1.0 / k);
        for sample in circle_run(centre, wall + f / k, r, f, 360) {
            let point = compliant.contact_point(&sample).unwrap();
            assert!(((point - centre).norm() - wall).abs() < 1e-9);
        }
        assert_eq!(
            compliant.contact_point(&ContactSample {
                tool_centre_t: centre,
                force_t: Vector2::zeros(),
                wall_normal_t: None,
            }),
            None
        );
    }

    #[test]
    fn smoothed_compensation_keeps_an_exact_circle_and_none_is_each_sample_s_own() {
        // An r 30 wall traced through a 5 kN/m flexure, sampled at 100 Hz 0.075 mm apart
        // (7.5 mm/s), 22 s around. The quadratic's error on the arc is of fourth order in the
        // 29 mrad each side of its ±0.1 s window spans: R·(ωh)⁴ of a few nanometres.
        let centre = Point2::new(0.1, 0.05);
        let (wall, r, k, f) = (0.030, 0.005, 5000.0, 5.39);
        let samples = circle_run(centre, wall + f / k, r, f, 2200);
        let times: Vec<f64> = (0..samples.len()).map(|i| i as f64 * 0.01).collect();
        let kept = vec![true; samples.len()];
        let raw = believed(r, 1.0 / k);
        let each: Vec<_> = samples.iter().map(|s| raw.contact_point(s)).collect();
        assert_eq!(raw.contact_points(&times, &samples, &kept), each);
        let smoothed = RadiusCompensation {
            path_smoothing: PathSmoothing::new(0.1).unwrap(),
            ..raw
        };
        for point in smoothed.contact_points(&times, &samples, &kept) {
            assert!(((point.unwrap() - centre).norm() - wall).abs() < 1e-9);
        }
    }

    #[test]
    fn clean_samples_are_all_kept_and_injected_outliers_removed() {
        let centre = Point2::new(0.0, 0.0);
        let mut samples = circle_run(centre, 0.030, 0.005, 5.39, 720);
        let clean = samples.clone();
        let glitches = [50, 200, 201 + 5, 400, 650];
        for &k in &glitches {
            // Turn the force by 40°: a normal no 0.2 mm step can explain.
            let rotation = nalgebra::Rotation2::new(40f64.to_radians());
            samples[k].force_t = rotation * samples[k].force_t;
        }
        // A 1 mm jump backward along the travel tangent.
        let outward = (samples[300].tool_centre_t - centre).normalize();
        samples[300].tool_centre_t -= Vector2::new(-outward.y, outward.x) * 0.001;
        samples[500].force_t *= 0.01; // below the contact threshold

        let filter = RejectionFilter::new(RejectionFilterConfig::default()).unwrap();
        let report = filter.apply(&samples);
        for (k, verdict) in report.verdicts.iter().enumerate() {
            let corrupted = glitches.contains(&k) || k == 300 || k == 500;
            assert_eq!(
                *verdict == Verdict::Kept,
                !corrupted,
                "sample {k}: {verdict:?}"
            );
            if !corrupted {
                assert_eq!(samples[k], clean[k]);
            }
        }
        assert_eq!(report.normal_jump, glitches.len());
        assert_eq!(report.no_contact, 1);
        assert_eq!(report.backward_step, 1);
        assert_eq!(report.rejected(), glitches.len() + 2);
    }

    /// Along y = 0 (force +y), into the corner at x = 0.1 - r, the normal swings to -x at
    /// `swing_deg` per sample while the centre creeps `creep` per sample, then the tool runs
    /// up the wall x = 0.1; samples 0.1 mm apart on the walls.
    fn corner_run(swing_deg: f64, creep: f64) -> (Vec<ContactSample>, std::ops::Range<usize>) {
        let (r, ds) = (0.005, 0.0001);
        let corner = Point2::new(0.1 - r, r);
        let mut samples = Vec::new();
        for k in 0..50 {
            samples.push(ContactSample {
                tool_centre_t: corner - Vector2::new((50 - k) as f64 * ds, 0.0),
                force_t: Vector2::new(0.0, 5.0),
                wall_normal_t: None,
            });
        }
        let steps = (90.0 / swing_deg).round() as usize;
        let diagonal = Vector2::new(1.0, 1.0).normalize();
        for k in 1..steps {
            let angle = std::f64::consts::FRAC_PI_2 * k as f64 / steps as f64;
            samples.push(ContactSample {
                tool_centre_t: corner + diagonal * (creep * k as f64),
                force_t: Vector2::new(-angle.sin(), angle.cos()) * 5.0,
                wall_normal_t: None,
            });
        }
        let swing = 50..samples.len();
        let exit = corner + diagonal * (creep * steps as f64);
        for k in 0..50 {
            samples.push(ContactSample {
                tool_centre_t: exit + Vector2::new(0.0, (k + 1) as f64 * ds),
                force_t: Vector2::new(-5.0, 0.0),
                wall_normal_t: None,
            });
        }
        (samples, swing)
    }

    #[test]
    fn a_slow_corner_swing_is_rejected_and_the_new_wall_accepted() {
        // 4.5° per sample while creeping 0.09 mm (as in a fig08 run at A): under the
        // 2.6° + 2° one neighbour comparison allows, over what three samples allow. The ends
        // of the swing, within 15° of a wall, look like a tight arc and may pass; the middle,
        // where the compensated point is furthest off, may not.
        let (samples, swing) = corner_run(4.5, 0.00009);
        let filter = RejectionFilter::new(RejectionFilterConfig::default()).unwrap();
        let report = filter.apply(&samples);
        let kept = |range: std::ops::Range<usize>| {
            report.verdicts[range].iter().all(|v| *v == Verdict::Kept)
        };
        assert!(kept(0..swing.start));
        for i in swing.clone() {
            let normal = samples[i].contact_normal().unwrap();
            let from_walls = normal.x.abs().min(normal.y.abs()).asin().to_degrees();
            if from_walls > 15.0 {
                assert_ne!(
                    report.verdicts[i],
                    Verdict::Kept,
                    "sample {i}, {from_walls:.1}°"
                );
            }
        }
        assert!(kept(swing.end..samples.len()));
    }

    #[test]
    fn a_sharp_corner_swing_is_rejected_and_the_new_wall_accepted() {
        // The normal swings to -x in place, in 10° steps.
        let (samples, swing) = corner_run(10.0, 0.0);
        assert_eq!(swing, 50..58);
        let filter = RejectionFilter::new(RejectionFilterConfig::default()).unwrap();
        let report = filter.apply(&samples);
        assert!(
            report.verdicts[..swing.start]
                .iter()
                .all(|v| *v == Verdict::Kept)
        );
        assert!(
            report.verdicts[swing.clone()]
                .iter()
                .all(|v| *v != Verdict::Kept),
            "{:?}",
            &report.verdicts[swing.clone()]
        );
        assert!(
            report.verdicts[swing.end..]
                .iter()
                .all(|v| *v == Verdict::Kept)
        );
    }
}

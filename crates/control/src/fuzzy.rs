//! The paper's fuzzy step-size law: e(k) → |Δx| by Table 1 and centre-of-gravity
//! defuzzification (Eq. 8), computed exactly.

use super::error::ConfigError;
use super::membership::{LinearPiece, Trapezoid};

/// Linguistic terms of the force error e(k) = F_set − |F|, N.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ErrorTerm {
    /// Negative big: pressing far too hard.
    NB,
    /// Negative medium.
    NM,
    /// Zero: on the set point.
    ZO,
    /// Positive medium.
    PM,
    /// Positive big: far too little force (e.g. no contact yet).
    PB,
}

impl ErrorTerm {
    /// All terms, left to right on the error axis.
    pub const ALL: [ErrorTerm; 5] = [Self::NB, Self::NM, Self::ZO, Self::PM, Self::PB];

    /// The term's name as the paper writes it.
    pub fn name(self) -> &'static str {
        match self {
            Self::NB => "NB",
            Self::NM => "NM",
            Self::ZO => "ZO",
            Self::PM => "PM",
            Self::PB => "PB",
        }
    }
}

/// Linguistic terms of the step magnitude |Δx|, m.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum StepTerm {
    /// Small step.
    S,
    /// Medium step.
    M,
    /// Big step.
    B,
}

impl StepTerm {
    /// All terms, smallest first.
    pub const ALL: [StepTerm; 3] = [Self::S, Self::M, Self::B];

    /// The term's name as the paper writes it.
    pub fn name(self) -> &'static str {
        match self {
            Self::S => "S",
            Self::M => "M",
            Self::B => "B",
        }
    }
}

/// The rule base of the paper's Table 1: NB→B, NM→M, ZO→S, PM→M, PB→B.
pub const RULES: [(ErrorTerm, StepTerm); 5] = [
    (ErrorTerm::NB, StepTerm::B),
    (ErrorTerm::NM, StepTerm::M),
    (ErrorTerm::ZO, StepTerm::S),
    (ErrorTerm::PM, StepTerm::M),
    (ErrorTerm::PB, StepTerm::B),
];

/// The membership functions of the fuzzy step law, in physical units.
///
/// Force errors outside `[-error_universe_n, +error_universe_n]` are clamped to its edge before
/// inference, so the outermost sets act as saturating shoulders.
#[derive(Debug, Clone, PartialEq)]
pub struct FuzzySets {
    /// Half-width E of the error universe `[-E, E]`, N.
    pub error_universe_n: f64,
    /// Membership functions of NB, NM, ZO, PM, PB (in [`ErrorTerm::ALL`] order), N.
    pub error_sets_n: [Trapezoid; 5],
    /// Membership functions of S, M, B (in [`StepTerm::ALL`] order), m per control period.
    pub step_sets_m: [Trapezoid; 3],
}

impl Default for FuzzySets {
    /// Sets sized for the paper's 0.55 kgf (5.394 N) set point, a contact stiffness of about
    /// 5 kN/m (the sensor's compliance) and a 100 Hz control rate.
    ///
    /// - Error universe ±5.394 N: with no contact e = +F_set, the top of PB.
    /// - ZO spans ±0.3 N (three sensor counts of 0.0981 N): inside it only S fires.
    /// - S peaks at 0 and ends at 10 µm: its centroid, 3.3 µm, is the step taken on the set
    ///   point, a dither of about ±0.017 N at 5 kN/m.
    /// - M is a symmetric triangle 10–55–100 µm (a symmetric set keeps the centroid fixed
    ///   while only it fires, so the curve stays non-decreasing in |e|); B saturates at
    ///   0.4–0.5 mm, centroid 0.36 mm, i.e. 36 mm/s of approach at 100 Hz.
    ///
    /// Against a spring wall of stiffness k the error evolves as e ← e − k·Δ(e). With these
    /// sets k·Δ(e)/|e| stays between 0.11 and 0.92 for |e| ≥ 0.02 N at k = 5 kN/m: every
    /// period removes part of the error without overshoot (up to about 5.4 kN/m; the loop
    /// still converges, with overshoot, up to about 10.9 kN/m).
    fn default() -> Self {
        let e = 5.393_657_5;
        Self {
            error_universe_n: e,
            error_sets_n: [
                Trapezoid::new(-e, -e, -3.0, -1.5),
                Trapezoid::triangle(-3.0, -1.5, -0.2),
                Trapezoid::triangle(-0.3, 0.0, 0.3),
                Trapezoid::triangle(0.2, 1.5, 3.0),
                Trapezoid::new(1.5, 3.0, e, e),
            ],
            step_sets_m: [
                Trapezoid::triangle(0.0, 0.0, 10e-6),
                Trapezoid::triangle(10e-6, 55e-6, 100e-6),
                Trapezoid::new(100e-6, 400e-6, 500e-6, 500e-6),
            ],
        }
    }
}

impl FuzzySets {
    /// The membership function of one error term.
    pub fn error_set(&self, term: ErrorTerm) -> &Trapezoid {
        &self.error_sets_n[term as usize]
    }

    /// The membership function of one step term.
    pub fn step_set(&self, term: StepTerm) -> &Trapezoid {
        &self.step_sets_m[term as usize]
    }

    fn validate(&self) -> Result<(), ConfigError> {
        let e = self.error_universe_n;
        super::error::check("error_universe_n", e, |v| v > 0.0, "must be > 0")?;
        for (term, set) in ErrorTerm::ALL.iter().zip(&self.error_sets_n) {
            set.validate(term.name())?;
        }
        for (term, set) in StepTerm::ALL.iter().zip(&self.step_sets_m) {
            set.validate(term.name())?;
            if set.a < 0.0 {
                return Err(ConfigError::NegativeStep {
                    set: term.name().to_owned(),
                    value: set.a,
                });
            }
        }
        self.check_coverage()
    }

    /// Every e in the universe must belong to some set with μ > 0. Between consecutive
    /// breakpoints every μ is linear and non-negative, so it is positive on the whole open
    /// interval exactly when it is positive at the midpoint: checking the breakpoints and the
    /// midpoints is exhaustive.
    fn check_coverage(&self) -> Result<(), ConfigError> {
        let e = self.error_universe_n;
        let mut points: Vec<f64> = self
            .error_sets_n
            .iter()
            .flat_map(|s| s.breakpoints_x())
            .chain([-e, e])
            .filter(|x| (-e..=e).contains(x))
            .collect();
        points.sort_by(f64::total_cmp);
        points.dedup();
        let midpoints: Vec<f64> = points.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
        let covered = |x: f64| self.error_sets_n.iter().any(|s| s.membership(x) > 0.0);
        match points.iter().chain(&midpoints).find(|&&x| !covered(x)) {
            None => Ok(()),
            Some(&x) => {
                let left = ErrorTerm::ALL
                    .iter()
                    .zip(&self.error_sets_n)
                    .filter(|(_, s)| s.d <= x)
                    .max_by(|a, b| a.1.d.total_cmp(&b.1.d))
                    .map_or("the universe's edge", |(t, _)| t.name());
                let right = ErrorTerm::ALL
                    .iter()
                    .zip(&self.error_sets_n)
                    .filter(|(_, s)| s.a >= x)
                    .min_by(|a, b| a.1.a.total_cmp(&b.1.a))
                    .map_or("the universe's edge", |(t, _)| t.name());
                Err(ConfigError::Uncovered {
                    error_n: x,
                    left: left.to_owned(),
                    right: right.to_owned(),
                })
            }
        }
    }
}

/// The self-tuning step law: maps the force error to a signed normal step by fuzzy inference.
///
/// Inference: μ_i = membership of e in error set i; each rule of [`RULES`] fires at μ_i (min
/// implication clips its step set at μ_i); the clipped sets are combined by max; the step
/// magnitude is the centre of gravity of that aggregate (Eq. 8). The aggregate is
/// piecewise-linear, so the centre of gravity is computed exactly, piece by piece, from the
/// breakpoints of the aggregate — no sampling grid.
///
/// The sign comes from e: positive e (too little force) gives a positive step, which the
/// tracking law applies *toward* the wall; negative e backs off; e = 0 gives 0.
#[derive(Debug, Clone, PartialEq)]
pub struct FuzzyStepLaw {
    sets: FuzzySets,
}

/// Upper bound on the number of candidate breakpoints of the aggregate: 3 sets × 4 corners,
/// 3 × 3 pieces crossing 3 clip levels, and 3 pairs × 3 × 3 piece intersections.
const MAX_CANDIDATES: usize = 12 + 27 + 27;

impl FuzzyStepLaw {
    /// Builds the law, rejecting invalid sets with an error naming the offending set.
    pub fn new(sets: FuzzySets) -> Result<Self, ConfigError> {
        sets.validate()?;
        Ok(Self { sets })
    }

    /// The sets this law was built from.
    pub fn sets(&self) -> &FuzzySets {
        &self.sets
    }

    /// Largest step magnitude the law can produce (the right foot of the widest step set), m.
    pub fn max_step_m(&self) -> f64 {
        self.sets
            .step_sets_m
            .iter()
            .map(|s| s.d)
            .fold(0.0, f64::max)
    }

    /// Firing strength of every rule's consequent: the max over the rules that share it.
    pub fn firing_levels(&self, error_n: f64) -> [f64; 3] {
        let e = error_n.clamp(-self.sets.error_universe_n, self.sets.error_universe_n);
        let mut levels = [0.0; 3];
        for (input, output) in RULES {
            let mu = self.sets.error_set(input).membership(e);
            let level = &mut levels[output as usize];
            *level = f64::max(*level, mu);
        }
        levels
    }

    /// Step magnitude |Δx| for a force error, m (centre of gravity of the aggregate).
    pub fn step_magnitude_m(&self, error_n: f64) -> f64 {
        let levels = self.firing_levels(error_n);
        let aggregate = |y: f64| {
            self.sets
                .step_sets_m
                .iter()
                .zip(levels)
                .map(|(set, level)| f64::min(level, set.membership(y)))
                .fold(0.0, f64::max)
        };

        let mut candidates = [0.0; MAX_CANDIDATES];
        let count = self.aggregate_breakpoints(&levels, &mut candidates);
        let candidates = &mut candidates[..count];
        candidates.sort_unstable_by(f64::total_cmp);

        let (mut area, mut moment) = (0.0, 0.0);
        for pair in candidates.windows(2) {
            let (y0, y1) = (pair[0], pair[1]);
            if y1 <= y0 {
                continue;
            }
            let (m0, m1) = (aggregate(y0), aggregate(y1));
            let width = y1 - y0;
            area += 0.5 * width * (m0 + m1);
            moment += width / 6.0 * (m0 * (2.0 * y0 + y1) + m1 * (y0 + 2.0 * y1));
        }
        if area > 0.0 { moment / area } else { 0.0 }
    }

    /// Signed step for a force error, m: `sign(e) · |Δx|(e)`, and 0 at e = 0.
    pub fn step_m(&self, error_n: f64) -> f64 {
        if error_n == 0.0 {
            0.0
        } else {
            error_n.signum() * self.step_magnitude_m(error_n)
        }
    }

    /// Fills `out` with every abscissa where the aggregate may change slope, returning the
    /// count. Between two consecutive such points the aggregate is linear.
    fn aggregate_breakpoints(&self, levels: &[f64; 3], out: &mut [f64; MAX_CANDIDATES]) -> usize {
        let mut count = 0;
        let mut push = |y: f64| {
            out[count] = y;
            count += 1;
        };
        let active = |j: usize| levels[j] > 0.0;
        for (j, set) in self.sets.step_sets_m.iter().enumerate() {
            if !active(j) {
                continue;
            }
            set.breakpoints_x().into_iter().for_each(&mut push);
            for piece in set.pieces().into_iter().flatten() {
                for (k, &level) in levels.iter().enumerate() {
                    if active(k)
                        && let Some(y) = level_crossing(&piece, level)
                    {
                        push(y);
                    }
                }
            }
        }
        for j in 0..3 {
            for k in (j + 1)..3 {
                if !(active(j) && active(k)) {
                    continue;
                }
                for p in self.sets.step_sets_m[j].pieces().into_iter().flatten() {
                    for q in self.sets.step_sets_m[k].pieces().into_iter().flatten() {
                        if let Some(y) = piece_intersection(&p, &q) {
                            push(y);
                        }
                    }
                }
            }
        }
        count
    }
}

/// Where a sloped piece crosses the horizontal line μ = level, strictly inside the piece.
fn level_crossing(piece: &LinearPiece, level: f64) -> Option<f64> {
    let slope = piece.slope();
    if slope == 0.0 {
        return None;
    }
    let y = piece.x0 + (level - piece.mu0) / slope;
    piece.contains_strictly(y).then_some(y)
}

/// Where two pieces of different sets intersect, strictly inside both.
fn piece_intersection(p: &LinearPiece, q: &LinearPiece) -> Option<f64> {
    let (sp, sq) = (p.slope(), q.slope());
    if sp == sq {
        return None;
    }
    // p.mu0 + sp (y - p.x0) = q.mu0 + sq (y - q.x0)
    let y = (q.mu0 - p.mu0 + sp * p.x0 - sq * q.x0) / (sp - sq);
    (p.contains_strictly(y) && q.contains_strictly(y)).then_some(y)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Simple symmetric sets with round numbers, for hand computation.
    fn hand_sets() -> FuzzySets {
        FuzzySets {
            error_universe_n: 4.0,
            error_sets_n: [
                Trapezoid::new(-4.0, -4.0, -3.0, -2.0),
                Trapezoid::triangle(-3.0, -2.0, 0.0),
                Trapezoid::triangle(-1.0, 0.0, 1.0),
                Trapezoid::triangle(0.0, 2.0, 3.0),
                Trapezoid::new(2.0, 3.0, 4.0, 4.0),
            ],
            step_sets_m: [
                Trapezoid::triangle(0.0, 1.0, 2.0),
                Trapezoid::triangle(1.0, 3.0, 5.0),
                Trapezoid::triangle(4.0, 6.0, 8.0),
            ],
        }
    }

    #[test]
    fn one_rule_firing_fully_gives_the_set_centroid() {
        let law = FuzzyStepLaw::new(hand_sets()).unwrap();
        // e = 0: ZO = 1, NM and PM are 0 at their feet; only S fires, at full strength.
        // The centroid of the triangle (0, 1, 2) is 1.
        assert_eq!(law.firing_levels(0.0), [1.0, 0.0, 0.0]);
        assert!((law.step_magnitude_m(0.0) - 1.0).abs() < 1e-12);
        assert_eq!(law.step_m(0.0), 0.0);
        // e = 3.5: only PB fires (1); centroid of B's triangle (4, 6, 8) is 6.
        assert!((law.step_m(3.5) - 6.0).abs() < 1e-12);
        assert!((law.step_m(-3.5) + 6.0).abs() < 1e-12);
    }

    #[test]
    fn a_clipped_single_set_matches_hand_integration() {
        let law = FuzzyStepLaw::new(hand_sets()).unwrap();
        // e = 2.5: PM = 0.5, PB = 0.5 → M and B both clipped at 0.5.
        // M clipped: trapezoid (1, 2, 4, 5) of height 0.5: area 1.5, centroid 3.
        // B clipped: trapezoid (4, 5, 7, 8) of height 0.5: area 1.5, centroid 6.
        // On [4, 5] they overlap and max(M, B) = M + B - min(M, B), where min(M, B) is a tent
        // of height 0.25 peaking at 4.5: area 0.125, centroid 4.5.
        let area = 1.5 + 1.5 - 0.125;
        let moment = 1.5 * 3.0 + 1.5 * 6.0 - 0.125 * 4.5;
        assert_eq!(law.firing_levels(2.5), [0.0, 0.5, 0.5]);
        assert!((law.step_m(2.5) - moment / area).abs() < 1e-12);
    }

    #[test]
    fn all_rules_firing_matches_hand_integration() {
        // Wide, overlapping error sets so that all five fire at e = 0.5.
        let sets = FuzzySets {
            error_universe_n: 10.0,
            error_sets_n: [
                Trapezoid::new(-10.0, -10.0, -9.0, 1.0),
                Trapezoid::triangle(-10.0, -4.0, 2.0),
                Trapezoid::triangle(-3.0, 0.0, 3.0),
                Trapezoid::triangle(-2.0, 4.0, 10.0),
                Trapezoid::new(-1.0, 9.0, 10.0, 10.0),
            ],
            step_sets_m: [
                Trapezoid::new(0.0, 0.0, 1.0, 2.0),
                Trapezoid::triangle(2.0, 3.0, 4.0),
                Trapezoid::new(4.0, 5.0, 6.0, 6.0),
            ],
        };
        let law = FuzzyStepLaw::new(sets).unwrap();
        let e = 0.5;
        // NB = (1 - 0.5)/10 = 0.05, NM = (2 - 0.5)/6 = 0.25, ZO = 1 - 0.5/3 = 5/6,
        // PM = (0.5 + 2)/6 = 5/12, PB = (0.5 + 1)/10 = 0.15.
        // S ← ZO = 5/6; M ← max(NM, PM) = 5/12; B ← max(NB, PB) = 0.15.
        let levels = law.firing_levels(e);
        let expected = [5.0 / 6.0, 5.0 / 12.0, 0.15];
        for (got, want) in levels.iter().zip(expected) {
            assert!((got - want).abs() < 1e-12, "{levels:?}");
        }
        // The clipped sets do not overlap (S ends at 2, M spans 2–4, B starts at 4), so the
        // aggregate's centre of gravity is the area-weighted mean of three trapezoids.
        // Clipped S at h: flat from 0 to 2 - h, then down to 2.
        let trapezoid = |a: f64, b: f64, c: f64, d: f64, h: f64| {
            // area and moment of a clipped trapezoid of height h (feet a, d; the clip points
            // b, c are where the sides reach h)
            let area = h * ((d - a) + (c - b)) / 2.0;
            let rise = if b > a {
                h * (b - a) / 2.0 * (a + 2.0 * (b - a) / 3.0)
            } else {
                0.0
            };
            let flat = h * (c - b) * (b + c) / 2.0;
            let fall = if d > c {
                h * (d - c) / 2.0 * (c + (d - c) / 3.0)
            } else {
                0.0
            };
            (area, rise + flat + fall)
        };
        let hs = 5.0 / 6.0;
        let s = trapezoid(0.0, 0.0, 2.0 - hs, 2.0, hs);
        let hm = 5.0 / 12.0;
        let m = trapezoid(2.0, 2.0 + hm, 4.0 - hm, 4.0, hm);
        let hb = 0.15;
        let b = trapezoid(4.0, 4.0 + hb, 6.0, 6.0, hb);
        let want = (s.1 + m.1 + b.1) / (s.0 + m.0 + b.0);
        assert!((law.step_magnitude_m(e) - want).abs() < 1e-12);
    }

    #[test]
    fn inputs_beyond_the_universe_saturate() {
        let law = FuzzyStepLaw::new(hand_sets()).unwrap();
        assert_eq!(law.step_m(40.0), law.step_m(4.0));
        assert_eq!(law.step_m(-40.0), law.step_m(-4.0));
    }

    #[test]
    fn a_gap_in_the_error_sets_is_rejected_with_its_neighbours() {
        let mut sets = hand_sets();
        sets.error_sets_n[2] = Trapezoid::triangle(-0.5, 0.0, 0.5);
        sets.error_sets_n[1] = Trapezoid::triangle(-3.0, -2.0, -1.0);
        let err = FuzzyStepLaw::new(sets).unwrap_err();
        match &err {
            ConfigError::Uncovered {
                left,
                right,
                error_n,
            } => {
                assert_eq!((left.as_str(), right.as_str()), ("NM", "ZO"));
                assert!((-1.0..=-0.5).contains(error_n));
            }
            other => panic!("unexpected {other}"),
        }
    }

    #[test]
    fn negative_and_unsorted_step_sets_are_rejected() {
        let mut sets = hand_sets();
        sets.step_sets_m[0] = Trapezoid::triangle(-1.0, 0.0, 1.0);
        assert!(matches!(
            FuzzyStepLaw::new(sets).unwrap_err(),
            ConfigError::NegativeStep { ref set, .. } if set == "S"
        ));
        let mut sets = hand_sets();
        sets.step_sets_m[2] = Trapezoid::new(4.0, 7.0, 6.0, 8.0);
        let err = FuzzyStepLaw::new(sets).unwrap_err();
        assert!(err.to_string().starts_with("B:"), "{err}");
    }

    #[test]
    fn non_finite_parameters_are_rejected() {
        let mut sets = hand_sets();
        sets.error_universe_n = f64::NAN;
        assert!(matches!(
            FuzzyStepLaw::new(sets).unwrap_err(),
            ConfigError::NonFinite { .. }
        ));
        let mut sets = hand_sets();
        sets.error_sets_n[4].d = f64::INFINITY;
        let err = FuzzyStepLaw::new(sets).unwrap_err();
        assert_eq!(err.to_string(), "PB[3]: must be a finite number");
    }

    #[test]
    fn default_sets_are_valid() {
        let law = FuzzyStepLaw::new(FuzzySets::default()).unwrap();
        assert!(law.max_step_m() > 0.0);
    }
}

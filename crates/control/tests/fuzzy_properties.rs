//! Properties of the fuzzy step law that must hold for every input, checked with proptest.

use proptest::prelude::*;
use scorbot_control::{FuzzySets, FuzzyStepLaw, Trapezoid};

fn default_law() -> FuzzyStepLaw {
    FuzzyStepLaw::new(FuzzySets::default()).unwrap()
}

/// Symmetric error sets built from random, sorted breakpoints: NB and PB mirror each other, as
/// do NM and PM, and ZO is symmetric about 0. Step sets are random but sorted.
fn symmetric_sets() -> impl Strategy<Value = FuzzySets> {
    (
        prop::collection::vec(0.05f64..1.0, 5),
        prop::collection::vec(0.0f64..1e-3, 12),
    )
        .prop_map(|(gaps, steps)| {
            // Positive-side breakpoints: 0 < z < m0 < m1 < m2 < b0 < E with ZO ending past m0.
            let mut acc = 0.0;
            let mut cum = [0.0; 5];
            for (c, g) in cum.iter_mut().zip(&gaps) {
                acc += g;
                *c = acc;
            }
            let [m0, z, m1, b0, m2] = cum;
            let e = m2 + 1.0;
            let mut s = steps;
            s.sort_by(f64::total_cmp);
            FuzzySets {
                error_universe_n: e,
                error_sets_n: [
                    Trapezoid::new(-e, -e, -m2, -b0),
                    Trapezoid::triangle(-m2, -m1, -m0),
                    Trapezoid::triangle(-z, 0.0, z),
                    Trapezoid::triangle(m0, m1, m2),
                    Trapezoid::new(b0, m2, e, e),
                ],
                step_sets_m: [
                    Trapezoid::new(s[0], s[1], s[2], s[3] + 1e-6),
                    Trapezoid::new(s[4], s[5], s[6], s[7] + 1e-6),
                    Trapezoid::new(s[8], s[9], s[10], s[11] + 1e-6),
                ],
            }
        })
}

proptest! {
    #[test]
    fn output_stays_within_the_output_universe(sets in symmetric_sets(), e in -20.0f64..20.0) {
        let law = FuzzyStepLaw::new(sets).unwrap();
        let lower = law.sets().step_sets_m.iter().map(|s| s.a).fold(f64::INFINITY, f64::min);
        let magnitude = law.step_magnitude_m(e);
        prop_assert!(magnitude >= lower - 1e-15 && magnitude <= law.max_step_m() + 1e-15,
            "{magnitude} outside [{lower}, {}]", law.max_step_m());
    }

    #[test]
    fn output_is_odd_for_symmetric_sets(sets in symmetric_sets(), e in -20.0f64..20.0) {
        let law = FuzzyStepLaw::new(sets).unwrap();
        prop_assert_eq!(law.step_m(-e), -law.step_m(e));
    }

    #[test]
    fn default_output_is_non_decreasing_in_the_error_magnitude(a in 0.0f64..8.0, b in 0.0f64..8.0) {
        let law = default_law();
        let (small, large) = if a <= b { (a, b) } else { (b, a) };
        let tolerance = 1e-15;
        prop_assert!(law.step_magnitude_m(small) <= law.step_magnitude_m(large) + tolerance);
        prop_assert!(law.step_magnitude_m(-small) <= law.step_magnitude_m(-large) + tolerance);
    }

    #[test]
    fn default_output_is_within_its_universe(e in -50.0f64..50.0) {
        let law = default_law();
        let step = law.step_m(e);
        prop_assert!(step.is_finite() && step.abs() <= law.max_step_m());
        prop_assert_eq!(step.signum() == e.signum() || step == 0.0, true);
    }
}

/// A brute-force reference: the centre of gravity by a fine midpoint sum over the universe
/// agrees with the exact computation to the sum's own accuracy.
#[test]
fn exact_centre_of_gravity_matches_a_fine_numerical_integral() {
    let law = default_law();
    let sets = law.sets().clone();
    let top = law.max_step_m();
    let n = 400_000;
    for e in [
        -5.0, -2.2, -1.0, -0.25, -0.1, 0.05, 0.21, 0.7, 1.6, 2.4, 4.0,
    ] {
        let levels = law.firing_levels(e);
        let (mut area, mut moment) = (0.0, 0.0);
        for i in 0..n {
            let y = (i as f64 + 0.5) * top / n as f64;
            let mu = sets
                .step_sets_m
                .iter()
                .zip(levels)
                .map(|(s, l)| f64::min(l, s.membership(y)))
                .fold(0.0, f64::max);
            area += mu;
            moment += mu * y;
        }
        let reference = moment / area;
        let exact = law.step_magnitude_m(e);
        assert!(
            (exact - reference).abs() < 1e-6 * reference,
            "e = {e}: exact {exact}, numerical {reference}"
        );
    }
}

/// The default sets are sized for a 5 kN/m contact. Against a spring wall the error evolves
/// as e ← e − k·Δ(e): each period removes part of the error without overshooting when
/// 0 < k·Δ(e)/|e| < 1. That must hold for every |e| ≥ 0.02 N; below, the loop settles into the
/// dither of the S step (k × its 3.3 µm centroid = 0.017 N).
#[test]
fn default_curve_corrects_without_overshoot_at_5_kn_per_m() {
    let law = default_law();
    let stiffness = 5000.0;
    let e_max = law.sets().error_universe_n;
    let n = 100_000;
    let gains: Vec<f64> = (0..=n)
        .map(|i| 0.02 + (e_max - 0.02) * i as f64 / n as f64)
        .flat_map(|e| [e, -e])
        .map(|e| stiffness * law.step_m(e) / e)
        .collect();
    let smallest = gains.iter().copied().fold(f64::INFINITY, f64::min);
    let largest = gains.iter().copied().fold(0.0, f64::max);
    eprintln!("secant loop gain k·Δ(e)/e: min {smallest}, max {largest}");
    assert!(smallest > 0.0, "a step of the wrong sign: gain {smallest}");
    assert!(largest < 1.0, "overshoot: gain {largest}");
}

//! Holding the fast plant against the reference: one scenario run on both arm plants
//! ([`ArmPlant::Chain`] and [`ArmPlant::Multibody`]) with the same controller, sensor and
//! seeds, and the figures that must agree compared within their bands.
//!
//! The bands, on the scenario as written:
//! - completion and stop reason equal;
//! - path RMS within 0.002 mm, path max within 0.005 mm;
//! - loop (simulated) time within 0.1 s;
//! - the force RMS error within 5 %, as the mean over [`SEEDS`] sensor seeds: with the
//!   realistic sensor one run's RMS is a draw. Its quantised feedback turns any change to the
//!   plant, however small, into a different sequence of counts within a second; the
//!   reference itself at 19, 20 and 21 solver iterations gives fig07 force RMS 0.0511,
//!   0.0486 and 0.0497 N.
//! - the joint servos' tool-centre tracking error with the same spectrum up to 50 Hz: the
//!   period-mean error ([`World::servo_tracking_error_t`], 100 Hz) by Welch's method (Hann
//!   windows of 2.56 s, half overlapping, the three axes summed), its RMS in each octave band
//!   from 0.78 to 50 Hz within a factor 1.25 (±1.9 dB) of the reference's, unless both lie
//!   under 0.05 µm, the resolution of the reference's f32 joint coordinates at the arm's
//!   reach.
//!
//! And with the ideal sensor (the flexure's force exactly, every step), where the trace is the
//! plant's own: the controlled contact force within one sensor count (0.01 kgf) on ≥ 99 % of
//! a 20 ms grid. With the realistic sensor the same quantisation makes that a measure of
//! chaos, not of the plant.
//!
//! Beside the candidate, the reference is held against itself at one solver iteration more
//! ([`Equivalence::reference_again`]): a change of no physics, the solver converged either
//! way. Where the reference misses a band against itself, that band measures the scenario's
//! own sensitivity (which sample a rejection filter lets through in a sharp corner, which of
//! two force levels a stick–slip loop settles in), and the verdict says so beside the
//! candidate's miss. The bands themselves stay as specified.

use std::time::Instant;

use nalgebra::Vector3;

use crate::controller::Controller;
use crate::replay::{LawRun, law_run};
use crate::report::{Metrics, RunCost};
use crate::runner;
use crate::scenario::Scenario;
use crate::sensor::SensorConfig;
use crate::units::STANDARD_GRAVITY as KGF;
use crate::world::{ArmPlant, World, WorldConfig, WorldError};

/// Sensor seeds the force RMS is averaged over: the scenario's, and the next ones.
pub const SEEDS: u64 = 8;

/// Largest relative difference of the force RMS error.
pub const FORCE_RMS_RELATIVE: f64 = 0.05;
/// Largest difference of the path RMS, mm.
pub const PATH_RMS_MM: f64 = 0.002;
/// Largest difference of the path maximum, mm.
pub const PATH_MAX_MM: f64 = 0.005;
/// Largest difference of the loop time, s.
pub const LOOP_TIME_S: f64 = 0.1;
/// Spacing of the force comparison grid, s.
pub const FORCE_GRID_S: f64 = 0.02;
/// One sensor count (the paper's sensor's resolution, 0.01 kgf), N.
pub const SENSOR_COUNT_N: f64 = 0.01 * KGF;
/// Smallest share of the grid within one count.
pub const FORCE_GRID_SHARE: f64 = 0.99;
/// The octave bands the servo tracking spectrum is compared in, Hz.
pub const SPECTRUM_BANDS_HZ: [(f64, f64); 6] = [
    (0.781_25, 1.562_5),
    (1.562_5, 3.125),
    (3.125, 6.25),
    (6.25, 12.5),
    (12.5, 25.0),
    (25.0, 50.0),
];
/// Largest ratio between the two plants' band RMS, either way.
pub const SPECTRUM_RATIO: f64 = 1.25;
/// Band RMS under which both plants count as equal (the reference's f32 resolution), m.
pub const SPECTRUM_FLOOR_M: f64 = 5e-8;
/// Welch segment length, periods.
const SEGMENT: usize = 256;

/// One plant's run of a scenario's first controller.
#[derive(Debug, Clone)]
pub struct PlantRun {
    /// The run, judged and scored as `run` scores it.
    pub run: LawRun,
    /// Each period's servo tracking error, task frame, m.
    pub servo_error_t: Vec<Vector3<f64>>,
}

impl PlantRun {
    /// Wall-clock time per physics step, µs (not deterministic).
    pub fn wall_us_per_step(&self) -> f64 {
        self.run.wall_time_s() * 1e6 / self.run.physics_steps().max(1) as f64
    }
}

/// Runs `scenario`'s first controller on the rapier world `config`.
pub fn run_with(scenario: &Scenario, config: WorldConfig) -> Result<PlantRun, WorldError> {
    let mut world = World::new(config, &scenario.workpiece, scenario.tool_start_t())?;
    let mut controller = scenario.controller.clone();
    let law = controller.name().to_owned();
    let compensation = controller.friction_compensation();
    let mut servo_error_t = Vec::new();
    let started = Instant::now();
    let record = runner::run(
        &mut controller,
        &mut world,
        scenario.max_duration_s,
        |_, world| servo_error_t.push(world.servo_tracking_error_t()),
    );
    let wall_time_s = started.elapsed().as_secs_f64();
    Ok(PlantRun {
        run: law_run(
            scenario,
            law,
            compensation,
            record,
            Some(RunCost {
                physics_steps: world.physics_steps(),
                wall_time_s,
            }),
        ),
        servo_error_t,
    })
}

/// The two plants' runs of one scenario and how they compare.
#[derive(Debug, Clone)]
pub struct Equivalence {
    /// The scenario's name.
    pub scenario: String,
    /// On `arm = "multibody"`, as written.
    pub reference: PlantRun,
    /// On `arm = "chain"`, as written.
    pub candidate: PlantRun,
    /// The force RMS error averaged over [`SEEDS`] seeds: reference, candidate, N.
    pub mean_force_rms_n: (f64, f64),
    /// With the ideal sensor: the reference's and the candidate's force RMS error, N.
    pub ideal_force_rms_n: (f64, f64),
    /// As written: the same share (for information; see the module notes).
    pub force_grid_share: f64,
    /// Per band of [`SPECTRUM_BANDS_HZ`]: the reference's and the candidate's RMS, m.
    pub spectrum_m: [(f64, f64); SPECTRUM_BANDS_HZ.len()],
    /// The candidate against the reference, run against run.
    pub candidate_difference: RunDifference,
    /// The reference against itself at one solver iteration more (one fewer at the limit).
    pub reference_again: RunDifference,
    /// The solver iterations of that second reference run.
    pub reference_again_iterations: usize,
    /// The run-against-run figures over the [`SEEDS`] seeds: the reference's, the
    /// candidate's.
    pub seed_spread: (SeedSpread, SeedSpread),
}

/// The least and the greatest of a plant's run-against-run figures over several seeds, each
/// as (least, greatest).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeedSpread {
    /// Path RMS, mm.
    pub path_rms_mm: (f64, f64),
    /// Path maximum, mm.
    pub path_max_mm: (f64, f64),
    /// Loop time, s.
    pub loop_time_s: (f64, f64),
}

impl SeedSpread {
    /// One run's figures.
    fn of(metrics: &Metrics) -> Self {
        let one = |x: f64| (x, x);
        Self {
            path_rms_mm: one(metrics.path.rms_error_mm),
            path_max_mm: one(metrics.path.max_error_mm),
            loop_time_s: one(metrics.sim_time_s),
        }
    }

    /// Widens the spread to another run's figures.
    fn include(&mut self, metrics: &Metrics) {
        let widen = |(low, high): (f64, f64), x: f64| (low.min(x), high.max(x));
        self.path_rms_mm = widen(self.path_rms_mm, metrics.path.rms_error_mm);
        self.path_max_mm = widen(self.path_max_mm, metrics.path.max_error_mm);
        self.loop_time_s = widen(self.loop_time_s, metrics.sim_time_s);
    }

    /// This spread's range on `band`, in words, when it is wider than the band; `None` when it
    /// is not, or when the band has no seeds (the ideal sensor's grid).
    fn wider_than(&self, band: RunBand) -> Option<String> {
        let (range, width, unit) = match band {
            RunBand::PathRms => (self.path_rms_mm, PATH_RMS_MM, "mm"),
            RunBand::PathMax => (self.path_max_mm, PATH_MAX_MM, "mm"),
            RunBand::LoopTime => (self.loop_time_s, LOOP_TIME_S, "s"),
            RunBand::IdealForceGrid => return None,
        };
        (range.1 - range.0 > width)
            .then(|| format!("{:.4}–{:.4} {unit} over {SEEDS} seeds", range.0, range.1))
    }
}

/// A band compared run against run, with no seeds to average over.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunBand {
    /// The path RMS, within [`PATH_RMS_MM`].
    PathRms,
    /// The path maximum, within [`PATH_MAX_MM`].
    PathMax,
    /// The loop time, within [`LOOP_TIME_S`].
    LoopTime,
    /// The ideal sensor's force, within one count on [`FORCE_GRID_SHARE`] of the grid.
    IdealForceGrid,
}

/// How far two runs of one scenario lie apart on the [`RunBand`]s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunDifference {
    /// |Δ path RMS|, mm.
    pub path_rms_mm: f64,
    /// |Δ path maximum|, mm.
    pub path_max_mm: f64,
    /// |Δ loop (simulated) time|, s.
    pub loop_time_s: f64,
    /// With the ideal sensor: the share of the 20 ms grid where the two controlled forces are
    /// within one count.
    pub ideal_force_grid_share: f64,
}

impl RunDifference {
    /// Runs `a` and `b` as written, `ideal_a` and `ideal_b` with the ideal sensor.
    fn between(a: &PlantRun, b: &PlantRun, ideal_a: &PlantRun, ideal_b: &PlantRun) -> Self {
        let (a_metrics, b_metrics) = (&a.run.metrics, &b.run.metrics);
        Self {
            path_rms_mm: (a_metrics.path.rms_error_mm - b_metrics.path.rms_error_mm).abs(),
            path_max_mm: (a_metrics.path.max_error_mm - b_metrics.path.max_error_mm).abs(),
            loop_time_s: (a_metrics.sim_time_s - b_metrics.sim_time_s).abs(),
            ideal_force_grid_share: force_grid_share(ideal_a, ideal_b),
        }
    }

    /// Every band the two runs are apart by more than, with the difference in words.
    pub fn failures(&self) -> Vec<(RunBand, String)> {
        let mut failures = Vec::new();
        if self.path_rms_mm > PATH_RMS_MM {
            let text = format!("path RMS differs by {:.4} mm", self.path_rms_mm);
            failures.push((RunBand::PathRms, text));
        }
        if self.path_max_mm > PATH_MAX_MM {
            let text = format!("path max differs by {:.4} mm", self.path_max_mm);
            failures.push((RunBand::PathMax, text));
        }
        if self.loop_time_s > LOOP_TIME_S {
            let text = format!("loop time differs by {:.3} s", self.loop_time_s);
            failures.push((RunBand::LoopTime, text));
        }
        if self.ideal_force_grid_share < FORCE_GRID_SHARE {
            let text = format!(
                "ideal sensor: force within one count on {:.2} % of the grid",
                self.ideal_force_grid_share * 100.0
            );
            failures.push((RunBand::IdealForceGrid, text));
        }
        failures
    }
}

/// Runs `scenario` on both plants (as written, over [`SEEDS`] seeds, and with the ideal
/// sensor) and compares them.
pub fn compare(scenario: &Scenario) -> Result<Equivalence, WorldError> {
    let config = |arm: ArmPlant, seed: u64| WorldConfig {
        seed,
        ..scenario.world_config_on(arm)
    };
    let seed = scenario.spec.seed;
    let reference = run_with(scenario, config(ArmPlant::Multibody, seed))?;
    let candidate = run_with(scenario, config(ArmPlant::Chain, seed))?;
    let mut force_rms = (
        reference.run.metrics.force.rms_error_n,
        candidate.run.metrics.force.rms_error_n,
    );
    let mut spread = (
        SeedSpread::of(&reference.run.metrics),
        SeedSpread::of(&candidate.run.metrics),
    );
    for other in 1..SEEDS {
        let seed = seed.wrapping_add(other);
        let reference = run_with(scenario, config(ArmPlant::Multibody, seed))?
            .run
            .metrics;
        let candidate = run_with(scenario, config(ArmPlant::Chain, seed))?
            .run
            .metrics;
        force_rms.0 += reference.force.rms_error_n;
        force_rms.1 += candidate.force.rms_error_n;
        spread.0.include(&reference);
        spread.1.include(&candidate);
    }
    // As `sensor = "ideal"` sets it: sampled at the faster of the physics and control rates.
    let period = scenario.period_s();
    let ideal = |arm: ArmPlant| WorldConfig {
        sensor: SensorConfig::ideal(1.0 / scenario.physics_step_s.min(period)),
        ..config(arm, seed)
    };
    let ideal_reference = run_with(scenario, ideal(ArmPlant::Multibody))?;
    let ideal_candidate = run_with(scenario, ideal(ArmPlant::Chain))?;
    let iterations = config(ArmPlant::Multibody, seed).solver_iterations;
    let again_iterations = if iterations < WorldConfig::MAX_SOLVER_ITERATIONS {
        iterations + 1
    } else {
        iterations - 1
    };
    let again = |config: WorldConfig| WorldConfig {
        solver_iterations: again_iterations,
        ..config
    };
    let reference_again = run_with(scenario, again(config(ArmPlant::Multibody, seed)))?;
    let ideal_reference_again = run_with(scenario, again(ideal(ArmPlant::Multibody)))?;
    let reference_bands = band_rms(&reference.servo_error_t, period);
    let candidate_bands = band_rms(&candidate.servo_error_t, period);
    Ok(Equivalence {
        scenario: scenario.name().to_owned(),
        mean_force_rms_n: (force_rms.0 / SEEDS as f64, force_rms.1 / SEEDS as f64),
        ideal_force_rms_n: (
            ideal_reference.run.metrics.force.rms_error_n,
            ideal_candidate.run.metrics.force.rms_error_n,
        ),
        force_grid_share: force_grid_share(&reference, &candidate),
        spectrum_m: std::array::from_fn(|i| (reference_bands[i], candidate_bands[i])),
        candidate_difference: RunDifference::between(
            &reference,
            &candidate,
            &ideal_reference,
            &ideal_candidate,
        ),
        reference_again: RunDifference::between(
            &reference,
            &reference_again,
            &ideal_reference,
            &ideal_reference_again,
        ),
        reference_again_iterations: again_iterations,
        seed_spread: spread,
        reference,
        candidate,
    })
}

impl Equivalence {
    /// Every band the candidate is outside of, in words; empty when it is equivalent.
    pub fn failures(&self) -> Vec<String> {
        let (r, c) = (&self.reference.run.metrics, &self.candidate.run.metrics);
        let mut failures = Vec::new();
        if r.completed != c.completed || r.stop_reason != c.stop_reason {
            failures.push(format!(
                "outcome: {} against {}",
                outcome(&self.candidate.run),
                outcome(&self.reference.run)
            ));
        }
        let force = relative(self.mean_force_rms_n.1, self.mean_force_rms_n.0);
        if force > FORCE_RMS_RELATIVE {
            failures.push(format!("mean force RMS differs by {:.1} %", force * 100.0));
        }
        let reference_misses = self.reference_again.failures();
        for (band, difference) in self.candidate_difference.failures() {
            let mut own: Vec<String> = reference_misses
                .iter()
                .filter(|(missed, _)| *missed == band)
                .map(|(_, own)| format!("at {} iterations {own}", self.reference_again_iterations))
                .collect();
            own.extend(self.seed_spread.0.wider_than(band));
            if own.is_empty() {
                failures.push(difference);
            } else {
                failures.push(format!(
                    "{difference} (the reference's own: {})",
                    own.join("; ")
                ));
            }
        }
        for (&(low, high), &(reference, candidate)) in
            SPECTRUM_BANDS_HZ.iter().zip(&self.spectrum_m)
        {
            if !spectra_agree(reference, candidate) {
                failures.push(format!(
                    "servo error {low:.2}–{high:.1} Hz: {:.3} µm against {:.3} µm",
                    candidate * 1e6,
                    reference * 1e6
                ));
            }
        }
        failures
    }

    /// The largest band ratio of the servo spectra, either way, over the bands above the
    /// floor (1 when every band is under it).
    pub fn worst_spectrum_ratio(&self) -> f64 {
        self.spectrum_m
            .iter()
            .filter(|(r, c)| r.max(*c) >= SPECTRUM_FLOOR_M)
            .map(|(r, c)| (r / c).max(c / r))
            .fold(1.0, f64::max)
    }

    /// The header of [`Self::table_row`]'s table (Markdown).
    pub fn table_header() -> String {
        format!(
            "| scenario | outcome (multibody / chain) | force RMS, N (mean of {SEEDS} seeds) | path RMS, mm | path max, mm | loop time, s | ideal sensor: force within 1 count | as written: within 1 count | servo spectrum, worst band ratio | µs per step | path max over {SEEDS} seeds, mm | the reference against itself, one solver iteration more: Δ path RMS, Δ path max, Δ loop time, ideal sensor within 1 count | verdict |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|"
        )
    }

    /// One row of the equivalence table (Markdown): each figure as reference → candidate.
    pub fn table_row(&self) -> String {
        let (r, c) = (&self.reference.run.metrics, &self.candidate.run.metrics);
        let failures = self.failures();
        let (force_r, force_c) = self.mean_force_rms_n;
        format!(
            "| {} | {} / {} | {:.4} → {:.4} ({:+.1} %) | {:.4} → {:.4} | {:.4} → {:.4} | {:.2} → {:.2} | {:.2} % | {:.1} % | {:.2} | {:.1} → {:.1} | {:.4}–{:.4} → {:.4}–{:.4} | {:.4} mm, {:.4} mm, {:.2} s, {:.2} % ({} iterations) | {} |",
            self.scenario,
            outcome(&self.reference.run),
            outcome(&self.candidate.run),
            force_r,
            force_c,
            (force_c / force_r - 1.0) * 100.0,
            r.path.rms_error_mm,
            c.path.rms_error_mm,
            r.path.max_error_mm,
            c.path.max_error_mm,
            r.sim_time_s,
            c.sim_time_s,
            self.candidate_difference.ideal_force_grid_share * 100.0,
            self.force_grid_share * 100.0,
            self.worst_spectrum_ratio(),
            self.reference.wall_us_per_step(),
            self.candidate.wall_us_per_step(),
            self.seed_spread.0.path_max_mm.0,
            self.seed_spread.0.path_max_mm.1,
            self.seed_spread.1.path_max_mm.0,
            self.seed_spread.1.path_max_mm.1,
            self.reference_again.path_rms_mm,
            self.reference_again.path_max_mm,
            self.reference_again.loop_time_s,
            self.reference_again.ideal_force_grid_share * 100.0,
            self.reference_again_iterations,
            if failures.is_empty() {
                "within bands".to_owned()
            } else {
                failures.join("; ")
            }
        )
    }
}

fn outcome(run: &LawRun) -> String {
    match (&run.metrics.completed, &run.metrics.stop_reason) {
        (true, _) => "completed".to_owned(),
        (false, Some(reason)) => reason.clone(),
        (false, None) => "not completed".to_owned(),
    }
}

fn relative(value: f64, reference: f64) -> f64 {
    (value - reference).abs() / reference.abs().max(f64::MIN_POSITIVE)
}

fn spectra_agree(reference: f64, candidate: f64) -> bool {
    reference.max(candidate) < SPECTRUM_FLOOR_M
        || (reference / candidate).max(candidate / reference) <= SPECTRUM_RATIO
}

/// The share of the 20 ms grid, over the shorter run, where the two controlled forces are
/// within one sensor count.
fn force_grid_share(reference: &PlantRun, candidate: &PlantRun) -> f64 {
    let rows = |run: &PlantRun| -> Vec<(f64, f64)> {
        run.run
            .record
            .rows
            .iter()
            .map(|row| (row.time_s, row.contact_force_n()))
            .collect()
    };
    let (r, c) = (rows(reference), rows(candidate));
    let end = r
        .last()
        .map_or(0.0, |l| l.0)
        .min(c.last().map_or(0.0, |l| l.0));
    let at = |rows: &[(f64, f64)], t: f64| {
        let i = rows.partition_point(|(time, _)| *time < t - 1e-9);
        rows.get(i).map_or(f64::NAN, |row| row.1)
    };
    let points = (end / FORCE_GRID_S).floor() as usize + 1;
    let within = (0..points)
        .filter(|&k| {
            let t = k as f64 * FORCE_GRID_S;
            (at(&r, t) - at(&c, t)).abs() <= SENSOR_COUNT_N
        })
        .count();
    within as f64 / points as f64
}

/// RMS of `series` (sampled every `period_s`) in each band of [`SPECTRUM_BANDS_HZ`], m, by
/// Welch's method: Hann windows of [`SEGMENT`] samples overlapping by half, each segment's
/// mean removed, the axes' powers summed. Parseval: the band's mean square is
/// Σ 2|X_k|² / (N Σw²) over its bins, averaged over the segments.
fn band_rms(series: &[Vector3<f64>], period_s: f64) -> [f64; SPECTRUM_BANDS_HZ.len()] {
    let n = SEGMENT;
    let window: Vec<f64> = (0..n)
        .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos())
        .collect();
    let window_power: f64 = window.iter().map(|w| w * w).sum();
    let resolution_hz = 1.0 / (n as f64 * period_s);
    let mut mean_square = [0.0; SPECTRUM_BANDS_HZ.len()];
    let mut segments = 0usize;
    let mut start = 0;
    while start + n <= series.len() {
        let segment = &series[start..start + n];
        let mean = segment.iter().sum::<Vector3<f64>>() / n as f64;
        for (band, &(low, high)) in SPECTRUM_BANDS_HZ.iter().enumerate() {
            let first = (low / resolution_hz).ceil() as usize;
            let last = ((high / resolution_hz).floor() as usize).min(n / 2);
            for k in first..=last {
                let mut power = 0.0;
                for axis in 0..3 {
                    let (mut re, mut im) = (0.0, 0.0);
                    for (i, (value, w)) in segment.iter().zip(&window).enumerate() {
                        let x = (value[axis] - mean[axis]) * w;
                        let phase = -2.0 * std::f64::consts::PI * (k * i) as f64 / n as f64;
                        re += x * phase.cos();
                        im += x * phase.sin();
                    }
                    power += re * re + im * im;
                }
                // Bins shared by two bands (an edge on a bin) count half in each.
                let share = if (k as f64 * resolution_hz - low).abs() < 1e-9
                    || (k as f64 * resolution_hz - high).abs() < 1e-9
                {
                    0.5
                } else {
                    1.0
                };
                mean_square[band] += share * 2.0 * power / (n as f64 * window_power);
            }
        }
        segments += 1;
        start += n / 2;
    }
    mean_square.map(|ms| (ms / segments.max(1) as f64).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each run-against-run band fails just past its width, and only that band.
    #[test]
    fn run_bands_fail_just_past_their_widths() {
        let within = RunDifference {
            path_rms_mm: PATH_RMS_MM,
            path_max_mm: PATH_MAX_MM,
            loop_time_s: LOOP_TIME_S,
            ideal_force_grid_share: FORCE_GRID_SHARE,
        };
        assert!(within.failures().is_empty());
        let past = |band: RunBand| {
            let mut d = within;
            match band {
                RunBand::PathRms => d.path_rms_mm *= 1.01,
                RunBand::PathMax => d.path_max_mm *= 1.01,
                RunBand::LoopTime => d.loop_time_s *= 1.01,
                RunBand::IdealForceGrid => d.ideal_force_grid_share -= 0.001,
            }
            d.failures().into_iter().map(|(b, _)| b).collect::<Vec<_>>()
        };
        for band in [
            RunBand::PathRms,
            RunBand::PathMax,
            RunBand::LoopTime,
            RunBand::IdealForceGrid,
        ] {
            assert_eq!(past(band), vec![band]);
        }
    }

    /// A seed spread is wider than a band once its greatest and least differ by more than the
    /// band; the ideal sensor's grid has no seeds.
    #[test]
    fn a_seed_spread_is_wider_than_a_band_past_its_width() {
        let mut spread = SeedSpread {
            path_rms_mm: (0.0050, 0.0050 + 0.9 * PATH_RMS_MM),
            path_max_mm: (0.0200, 0.0200 + 0.9 * PATH_MAX_MM),
            loop_time_s: (38.0, 38.0 + 0.9 * LOOP_TIME_S),
        };
        for band in [RunBand::PathRms, RunBand::PathMax, RunBand::LoopTime] {
            assert_eq!(spread.wider_than(band), None, "{band:?}");
        }
        spread.path_max_mm.1 = 0.0951;
        assert_eq!(
            spread.wider_than(RunBand::PathMax).as_deref(),
            Some("0.0200–0.0951 mm over 8 seeds")
        );
        assert_eq!(spread.wider_than(RunBand::PathRms), None);
        assert_eq!(spread.wider_than(RunBand::IdealForceGrid), None);
    }

    /// A sine of amplitude A in one band carries its RMS A/√2 there and nothing elsewhere
    /// (beyond the Hann window's leakage into the next bin).
    #[test]
    fn a_sine_shows_its_rms_in_its_own_band() {
        let period = 0.01;
        let amplitude = 2e-6;
        let frequency = 9.0; // the 6.25–12.5 Hz band
        let series: Vec<Vector3<f64>> = (0..4000)
            .map(|i| {
                let t = i as f64 * period;
                Vector3::new(
                    amplitude * (2.0 * std::f64::consts::PI * frequency * t).sin(),
                    0.0,
                    3e-6,
                )
            })
            .collect();
        let bands = band_rms(&series, period);
        let expected = amplitude / 2f64.sqrt();
        assert!((bands[3] - expected).abs() < 0.03 * expected, "{bands:?}");
        for (i, band) in bands.iter().enumerate().filter(|(i, _)| *i != 3) {
            assert!(*band < 0.01 * expected, "band {i}: {band}");
        }
    }
}

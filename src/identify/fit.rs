//! The fit: the searched keys moved over the discrepancy of the training runs' open-loop
//! replays, first by CMA-ES over the keys' bounds (global, no gradient, robust to the
//! contact's kinks), then by Levenberg–Marquardt from its best candidate (the residuals'
//! own Jacobian, by central differences, converging to the minimum's floor in a few
//! iterations where CMA-ES creeps); then the curvature of the discrepancy there, which gives
//! each key's standard error and shows the directions the runs do not constrain.
//!
//! Every key moves in the search's coordinate u ∈ [0, 1] between its bounds in its own scale
//! ([`Dimension`]), as in `tune`.

use nalgebra::{DMatrix, DVector, SymmetricEigen};

use super::discrepancy::{self, Discrepancy, Weights};
use super::open_loop::{self, SimulatedRow};
use super::recording::Recording;
use crate::scenario::{Scenario, keys};
use crate::tune::search::{Dimension, Next, Search, SearchError, Told, outside_squared};

/// The cost of a candidate whose cell cannot be built or replayed (a trip, a value the
/// scenario refuses): worse than any replay's.
pub const FAILED_COST: f64 = 1e12;

/// The step of the central differences, in coordinates.
const DIFFERENCE_STEP: f64 = 1e-2;

/// A key's standard error above this fraction of its bounds' width (in its scale) leaves it
/// not identified by the runs.
pub const IDENTIFIABLE_FRACTION: f64 = 0.1;

/// A coordinate this close to 0 or 1 is on its bound.
pub const ON_BOUND: f64 = 1e-3;

/// One searched key.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchedKey {
    /// The scenario key.
    pub key: String,
    /// The window the search moves it in (its bounds, or less for the latency).
    pub window: Dimension,
}

/// What a candidate is judged on: the cell's nominal scenario, the keys moved, the runs and
/// the residuals' weights.
pub struct Problem<'a> {
    /// The cell as believed.
    pub base: &'a Scenario,
    /// The keys searched.
    pub keys: Vec<SearchedKey>,
    /// The runs fitted on.
    pub runs: &'a [Recording],
    /// The residuals' weights.
    pub weights: Weights,
    /// Worker threads.
    pub jobs: usize,
}

impl Problem<'_> {
    /// The keys' values at `point` (coordinates, clamped to the window).
    pub fn values(&self, point: &[f64]) -> Vec<f64> {
        self.keys
            .iter()
            .zip(point)
            .map(|(key, &u)| key.window.value(u))
            .collect()
    }

    /// The scenario changes that set the keys to their values at `point`.
    pub fn changes(&self, point: &[f64]) -> Vec<(String, toml::Value)> {
        self.keys
            .iter()
            .zip(self.values(point))
            .map(|(key, value)| (key.key.clone(), toml::Value::Float(value)))
            .collect()
    }

    /// `runs` replayed on the cell at `point`, or why it cannot be.
    pub fn replayed(&self, point: &[f64], runs: &[Recording]) -> Result<Replayed, String> {
        replayed(self.base, &self.changes(point), runs, &self.weights)
    }

    /// What the search minimises at `point`: the training discrepancy, plus the squared
    /// distance outside the box (so the search comes back in), or [`FAILED_COST`].
    pub fn cost(&self, point: &[f64]) -> f64 {
        let inside: Vec<f64> = point.iter().map(|u| u.clamp(0.0, 1.0)).collect();
        let value = self
            .replayed(&inside, self.runs)
            .map_or(FAILED_COST, |r| r.discrepancy().total);
        value + outside_squared(point)
    }

    /// The training residuals at `point`, all runs end to end, or `None` if it has none.
    fn stacked(&self, point: &[f64]) -> Option<DVector<f64>> {
        self.replayed(point, self.runs).ok().map(|r| r.stacked())
    }

    /// The Jacobian in coordinates of the training residuals at `point`, by central
    /// differences (one-sided at a bound), the replays on the worker threads.
    fn jacobian(&self, point: &[f64]) -> Option<DMatrix<f64>> {
        let shifted: Vec<(usize, f64)> = (0..point.len())
            .flat_map(|i| {
                let up = (point[i] + DIFFERENCE_STEP).min(1.0);
                let down = (point[i] - DIFFERENCE_STEP).max(0.0);
                [(i, up), (i, down)]
            })
            .collect();
        let moved = crate::parallel::map(&shifted, self.jobs, |&(i, u)| {
            let mut moved = point.to_vec();
            moved[i] = u;
            self.stacked(&moved)
        });
        let rows = moved.first()?.as_ref()?.len();
        let mut jacobian = DMatrix::zeros(rows, point.len());
        for (i, pair) in moved.chunks(2).enumerate() {
            let (Some(up), Some(down)) = (&pair[0], &pair[1]) else {
                return None;
            };
            let width = shifted[2 * i].1 - shifted[2 * i + 1].1;
            jacobian.set_column(i, &((up - down) / width));
        }
        Some(jacobian)
    }
}

/// Runs replayed on one cell: what each measured, period by period, and its weighted
/// residuals against its recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Replayed {
    /// Each run's replay.
    pub simulated: Vec<Vec<SimulatedRow>>,
    /// Each run's weighted residuals ([`discrepancy::residuals`]).
    pub residuals: Vec<Vec<f64>>,
}

impl Replayed {
    /// The discrepancy over every run.
    pub fn discrepancy(&self) -> Discrepancy {
        discrepancy::summarise(&self.residuals)
    }

    /// Every run's residuals end to end.
    pub fn stacked(&self) -> DVector<f64> {
        DVector::from_iterator(
            self.residuals.iter().map(Vec::len).sum(),
            self.residuals.iter().flatten().copied(),
        )
    }
}

/// The open-loop replays of `runs` on `base` with `changes`, measuring expected values.
pub fn replay(
    base: &Scenario,
    changes: &[(String, toml::Value)],
    runs: &[Recording],
) -> Result<Vec<Vec<SimulatedRow>>, String> {
    let scenario = open_loop::expected(base, changes).map_err(|e| e.to_string())?;
    runs.iter()
        .map(|run| open_loop::simulate(&scenario, &run.commands()).map_err(|e| e.to_string()))
        .collect()
}

/// `runs` replayed on `base` with `changes`, with their residuals weighted by `weights`.
pub fn replayed(
    base: &Scenario,
    changes: &[(String, toml::Value)],
    runs: &[Recording],
    weights: &Weights,
) -> Result<Replayed, String> {
    let simulated = replay(base, changes, runs)?;
    let residuals = simulated
        .iter()
        .zip(runs)
        .map(|(simulated, run)| discrepancy::residuals(run.rows(), simulated, weights))
        .collect();
    Ok(Replayed {
        simulated,
        residuals,
    })
}

/// Where the global search ended.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchOutcome {
    /// The best candidate (coordinates, clamped).
    pub best: Vec<f64>,
    /// Its cost.
    pub cost: f64,
    /// Each generation's best cost.
    pub generations: Vec<f64>,
    /// Why the search stopped before its budget, if it did.
    pub converged: Option<String>,
    /// Replays run.
    pub evaluations: usize,
}

/// CMA-ES from `search` for at most `generations`, the candidates of a generation on the
/// worker threads; `told` holds the generations already scored (a resumed fit), and
/// `scored` hears of each new one.
pub fn search(
    problem: &Problem,
    search: &Search,
    generations: usize,
    told: &mut Vec<Told>,
    scored: &mut dyn FnMut(&[Told]),
) -> Result<SearchOutcome, SearchError> {
    let mut converged = None;
    while told.len() < generations {
        match search.next(told)? {
            Next::Candidates(points) => {
                let costs = crate::parallel::map(&points, problem.jobs, |p| problem.cost(p));
                told.push(points.into_iter().zip(costs).collect());
                scored(told);
            }
            Next::Converged(reason) => {
                converged = Some(reason);
                break;
            }
        }
    }
    let best_of = |generation: &Told| {
        generation
            .iter()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .cloned()
    };
    let (best, cost) = told.iter().filter_map(best_of).fold(
        (search.start.clone(), f64::INFINITY),
        |(p, c), (q, d)| {
            if d < c { (q, d) } else { (p, c) }
        },
    );
    let cost = if told.is_empty() {
        problem.cost(&best)
    } else {
        cost
    };
    Ok(SearchOutcome {
        best: best.iter().map(|u| u.clamp(0.0, 1.0)).collect(),
        cost,
        generations: told
            .iter()
            .filter_map(|g| best_of(g).map(|(_, c)| c))
            .collect(),
        converged,
        evaluations: told.iter().map(Vec::len).sum(),
    })
}

/// Where the refinement ended.
#[derive(Debug, Clone, PartialEq)]
pub struct Refined {
    /// The point (coordinates).
    pub point: Vec<f64>,
    /// Its training discrepancy.
    pub cost: f64,
    /// Iterations that lowered it.
    pub accepted: usize,
}

/// Levenberg–Marquardt from `start` for at most `iterations`, each step kept inside the box:
/// a step is taken only if it lowers the discrepancy; the damping falls tenfold after one
/// that does and rises tenfold after one that does not.
pub fn refine(problem: &Problem, start: &[f64], iterations: usize) -> Refined {
    let mut point = start.to_vec();
    let Some(mut residuals) = problem.stacked(&point) else {
        return Refined {
            point,
            cost: FAILED_COST,
            accepted: 0,
        };
    };
    let mut cost = residuals.norm_squared();
    let count = residuals.len().max(1) as f64;
    let mut damping = 1e-3;
    let mut accepted = 0;
    for _ in 0..iterations {
        let Some(jacobian) = problem.jacobian(&point) else {
            break;
        };
        let normal = jacobian.transpose() * &jacobian;
        let gradient = jacobian.transpose() * &residuals;
        let mut improved = false;
        for _ in 0..8 {
            let mut system = normal.clone();
            for i in 0..point.len() {
                system[(i, i)] += damping * normal[(i, i)].max(1e-12);
            }
            let Some(step) = system.cholesky().map(|c| c.solve(&(-&gradient))) else {
                damping *= 10.0;
                continue;
            };
            let moved: Vec<f64> = point
                .iter()
                .zip(step.iter())
                .map(|(u, s)| (u + s).clamp(0.0, 1.0))
                .collect();
            match problem.stacked(&moved) {
                Some(next) if next.norm_squared() < cost => {
                    let relative = (cost - next.norm_squared()) / cost.max(f64::MIN_POSITIVE);
                    point = moved;
                    cost = next.norm_squared();
                    residuals = next;
                    damping = (damping / 10.0).max(1e-9);
                    accepted += 1;
                    improved = relative > 1e-9;
                    break;
                }
                _ => damping *= 10.0,
            }
        }
        if !improved {
            break;
        }
    }
    Refined {
        point,
        cost: cost / count,
        accepted,
    }
}

/// The discrepancy's curvature at a point: each key's standard error in coordinates, and the
/// residuals' scale it was taken with.
#[derive(Debug, Clone, PartialEq)]
pub struct Curvature {
    /// Each key's standard error, coordinates (infinite along a direction the runs leave
    /// flat).
    pub std_error: Vec<f64>,
    /// The residual variance s² = Σr²/(m − p) the covariance is scaled by, at least 1 (the
    /// believed sensor noise: a noise-free run is not taken as proof of a perfect fit).
    pub scale: f64,
}

/// The Gauss–Newton covariance s²(JᵀJ)⁻¹ at `point`, where the training residuals are
/// `residuals`, with every eigen-direction of JᵀJ below 1e-14 of its largest taken as flat
/// (infinite variance for the keys on it).
pub fn curvature(problem: &Problem, point: &[f64], residuals: &DVector<f64>) -> Option<Curvature> {
    let jacobian = problem.jacobian(point)?;
    let p = point.len();
    let freedom = residuals.len().saturating_sub(p).max(1) as f64;
    let scale = (residuals.norm_squared() / freedom).max(1.0);
    let eigen = SymmetricEigen::new(jacobian.transpose() * &jacobian);
    let largest = eigen.eigenvalues.iter().copied().fold(0.0, f64::max);
    let mut variance = vec![0.0; p];
    for (k, &lambda) in eigen.eigenvalues.iter().enumerate() {
        let direction = eigen.eigenvectors.column(k);
        for (i, v) in variance.iter_mut().enumerate() {
            let loading = direction[i] * direction[i];
            if lambda <= 1e-14 * largest || lambda <= 0.0 {
                if loading > 1e-6 {
                    *v = f64::INFINITY;
                }
            } else {
                *v += scale * loading / lambda;
            }
        }
    }
    Some(Curvature {
        std_error: variance.into_iter().map(f64::sqrt).collect(),
        scale,
    })
}

/// The value `key` holds in `scenario`, if it holds a number there.
pub fn belief(scenario: &Scenario, key: &str) -> Option<f64> {
    keys::get_number(&scenario.document(), key)
}

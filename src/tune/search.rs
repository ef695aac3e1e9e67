//! The search: CMA-ES (the `cmaes` crate, Hansen's algorithm) over the parameters, each
//! mapped onto [0, 1] between its bounds in its own scale, so one step size suits a gain
//! spanning decades and a breakpoint in newtons alike.
//!
//! The optimiser is never kept between generations. Its state is a pure function of its seed
//! and of the values it has been told, and those are the generations' results on disk, so
//! the next generation's candidates are found by replaying the search from its seed through
//! every generation told. A tuning stopped at any point, even mid-generation, carries on
//! exactly where it was, and a log that does not match its seed (the tuning file changed) is
//! named rather than silently mixed.
//!
//! A generation's draws depend on the optimiser's state only, not on the values its own
//! candidates will get, so the candidates of the generation not yet told are read off a
//! replay that answers them with a placeholder and is then thrown away.

use std::cell::RefCell;
use std::rc::Rc;

use cmaes::{CMAESOptions, DVector};

use super::spec::{Parameter, Scale};

/// A searched parameter's map between its value and the search's coordinate u ∈ [0, 1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dimension {
    low: f64,
    high: f64,
    scale: Scale,
}

impl Dimension {
    /// The map of `parameter` between its bounds.
    pub fn of(parameter: &Parameter) -> Self {
        let [low, high] = parameter.bounds;
        Self {
            low,
            high,
            scale: parameter.scale,
        }
    }

    /// The map of `[low, high]` in a linear scale.
    pub fn linear(low: f64, high: f64) -> Self {
        Self {
            low,
            high,
            scale: Scale::Linear,
        }
    }

    /// The lower bound.
    pub fn low(&self) -> f64 {
        self.low
    }

    /// The upper bound.
    pub fn high(&self) -> f64 {
        self.high
    }

    /// The value at coordinate `u`, clamped to the bounds (each bound exactly at and beyond
    /// its end of the interval).
    pub fn value(&self, u: f64) -> f64 {
        if u <= 0.0 {
            return self.low;
        }
        if u >= 1.0 {
            return self.high;
        }
        let value = match self.scale {
            Scale::Linear => self.low + (self.high - self.low) * u,
            Scale::Log => (self.low.ln() + (self.high.ln() - self.low.ln()) * u).exp(),
        };
        // Rounding in exp/ln must not step outside the bounds the ranges check.
        value.clamp(self.low, self.high)
    }

    /// How fast the value moves with the coordinate at `u`, value per unit coordinate.
    pub fn slope(&self, u: f64) -> f64 {
        match self.scale {
            Scale::Linear => self.high - self.low,
            Scale::Log => self.value(u) * (self.high.ln() - self.low.ln()),
        }
    }

    /// The coordinate of `value`.
    pub fn coordinate(&self, value: f64) -> f64 {
        match self.scale {
            Scale::Linear => (value - self.low) / (self.high - self.low),
            Scale::Log => (value.ln() - self.low.ln()) / (self.high.ln() - self.low.ln()),
        }
    }
}

/// The squared distance of `point` outside the unit box: what the boundary penalty weighs.
pub fn outside_squared(point: &[f64]) -> f64 {
    point.iter().map(|u| (u - u.clamp(0.0, 1.0)).powi(2)).sum()
}

/// The search as configured: where it starts, how far it steps, how many candidates a
/// generation and the seed of its draws.
#[derive(Debug, Clone, PartialEq)]
pub struct Search {
    /// The first mean, in coordinates.
    pub start: Vec<f64>,
    /// The first step size, in coordinates.
    pub step: f64,
    /// Candidates a generation.
    pub population: usize,
    /// Seed of the draws.
    pub seed: u64,
}

/// One generation told: each candidate's point (coordinates) and the value it scored.
pub type Told = Vec<(Vec<f64>, f64)>;

/// What the search does next.
#[derive(Debug, Clone, PartialEq)]
pub enum Next {
    /// Evaluate these candidates (coordinates), in order.
    Candidates(Vec<Vec<f64>>),
    /// The search has converged after the generations told: why, in CMA-ES's words.
    Converged(String),
}

/// Why the search cannot go on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SearchError {
    /// The optimiser refused its options.
    #[error("the optimiser refuses its options: {0}")]
    Options(String),
    /// A generation told is not the one the seed draws.
    #[error(
        "generation {generation}, candidate {candidate} is not the point this seed draws: the log was made by another tuning file, seed or optimiser version"
    )]
    Mismatch {
        /// The generation.
        generation: usize,
        /// The candidate within it.
        candidate: usize,
    },
}

impl Search {
    /// The candidates of the generation after `told`, or why the search has stopped:
    /// CMA-ES replayed from its seed through every generation told.
    pub fn next(&self, told: &[Told]) -> Result<Next, SearchError> {
        let replay = Rc::new(RefCell::new(Replay {
            told: told.to_vec(),
            generation: 0,
            candidate: 0,
            asked: Vec::new(),
            mismatch: None,
        }));
        let objective = Rc::clone(&replay);
        let mut cmaes = CMAESOptions::new(self.start.clone(), self.step)
            .population_size(self.population)
            .seed(self.seed)
            .build(move |x: &DVector<f64>| objective.borrow_mut().evaluate(x))
            .map_err(|e| SearchError::Options(format!("{e:?}")))?;
        for _ in 0..told.len() {
            let end = cmaes.next();
            if let Some(mismatch) = replay.borrow_mut().mismatch.take() {
                return Err(mismatch);
            }
            if let Some(end) = end {
                let reasons: Vec<String> = end.reasons.iter().map(|r| format!("{r:?}")).collect();
                return Ok(Next::Converged(reasons.join(", ")));
            }
        }
        // The placeholder values of this last step make its update meaningless; only the
        // points it asked for are kept.
        let _ = cmaes.next();
        let mut replay = replay.borrow_mut();
        match replay.mismatch.take() {
            Some(mismatch) => Err(mismatch),
            None => Ok(Next::Candidates(std::mem::take(&mut replay.asked))),
        }
    }
}

/// The objective the optimiser is replayed with: the values told, generation by generation,
/// and a placeholder for the generation not yet told, whose points it keeps.
struct Replay {
    told: Vec<Told>,
    generation: usize,
    candidate: usize,
    asked: Vec<Vec<f64>>,
    mismatch: Option<SearchError>,
}

impl Replay {
    fn evaluate(&mut self, x: &DVector<f64>) -> f64 {
        let point: Vec<f64> = x.iter().copied().collect();
        let value = match self.told.get(self.generation) {
            Some(generation) => match generation.get(self.candidate) {
                Some((told_point, value)) if *told_point == point => *value,
                _ => {
                    self.mismatch.get_or_insert(SearchError::Mismatch {
                        generation: self.generation,
                        candidate: self.candidate,
                    });
                    0.0
                }
            },
            None => {
                self.asked.push(point);
                0.0
            }
        };
        self.candidate += 1;
        if self
            .told
            .get(self.generation)
            .is_some_and(|g| self.candidate == g.len())
        {
            self.generation += 1;
            self.candidate = 0;
        }
        value
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn search(start: Vec<f64>, seed: u64) -> Search {
        Search {
            start,
            step: 0.25,
            population: 8,
            seed,
        }
    }

    /// Runs the search on `f` (of the coordinates) for up to `generations`, telling each
    /// generation its values as `tune` does; returns every point told with its value.
    fn minimise(search: &Search, f: impl Fn(&[f64]) -> f64, generations: usize) -> Vec<Told> {
        let mut told: Vec<Told> = Vec::new();
        for _ in 0..generations {
            match search.next(&told).unwrap() {
                Next::Candidates(points) => told.push(
                    points
                        .into_iter()
                        .map(|p| {
                            let value = f(&p);
                            (p, value)
                        })
                        .collect(),
                ),
                Next::Converged(_) => break,
            }
        }
        told
    }

    #[test]
    fn the_replayed_search_finds_a_quadratic_s_minimum() {
        // An ill-conditioned bowl with its minimum at (0.3, 0.7, 0.55): the replayed search,
        // told one generation at a time, must close in on the analytic minimum.
        let minimum = [0.3, 0.7, 0.55];
        let bowl = |p: &[f64]| {
            p.iter()
                .zip(minimum)
                .zip([1.0, 10.0, 100.0])
                .map(|((x, m), w)| w * (x - m).powi(2))
                .sum::<f64>()
        };
        let told = minimise(&search(vec![0.5; 3], 7), bowl, 60);
        let (best, value) = told
            .iter()
            .flatten()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        assert!(*value < 1e-8, "{value} at {best:?}");
        for (x, m) in best.iter().zip(minimum) {
            assert!((x - m).abs() < 1e-3, "{best:?}");
        }
    }

    #[test]
    fn the_same_seed_draws_the_same_generations_and_another_does_not() {
        let f = |p: &[f64]| p.iter().map(|x| (x - 0.2).powi(2)).sum::<f64>();
        let a = minimise(&search(vec![0.5, 0.5], 11), f, 5);
        let b = minimise(&search(vec![0.5, 0.5], 11), f, 5);
        let c = minimise(&search(vec![0.5, 0.5], 12), f, 5);
        assert_eq!(a, b);
        assert_ne!(a[0], c[0]);
    }

    #[test]
    fn a_log_that_is_not_this_seed_s_is_named() {
        let s = search(vec![0.5, 0.5], 3);
        let f = |p: &[f64]| p[0] + p[1];
        let mut told = minimise(&s, f, 3);
        told[1][4].0[1] += 1e-12;
        assert_eq!(
            s.next(&told),
            Err(SearchError::Mismatch {
                generation: 1,
                candidate: 4
            })
        );
    }

    #[test]
    fn a_dimension_maps_its_bounds_onto_the_unit_interval() {
        let linear = Dimension {
            low: -2.0,
            high: 6.0,
            scale: Scale::Linear,
        };
        assert_eq!(linear.value(0.25), 0.0);
        assert_eq!(linear.coordinate(0.0), 0.25);
        assert_eq!(linear.value(-0.5), -2.0);
        assert_eq!(linear.value(1.5), 6.0);
        let log = Dimension {
            low: 0.1,
            high: 1000.0,
            scale: Scale::Log,
        };
        // A decade a quarter of the way.
        assert!((log.value(0.25) - 1.0).abs() < 1e-12);
        assert!((log.coordinate(100.0) - 0.75).abs() < 1e-12);
        assert_eq!(log.value(1.0), 1000.0);
        assert_eq!(outside_squared(&[0.5, -0.5, 1.25]), 0.25 + 0.0625);
    }
}

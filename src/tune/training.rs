//! The training set: each training scenario as the candidates run it, and each searched
//! parameter's map between its value and the search's coordinate.

use std::collections::BTreeMap;
use std::path::PathBuf;

use super::search::Dimension;
use crate::scenario::Scenario;

/// The training scenarios as the candidates run them, and the parameters' maps.
#[derive(Debug, Clone)]
pub struct TrainingSet {
    /// The tuning file.
    pub tuning_file: PathBuf,
    /// Each training scenario with the law, the tuning's `[set]` and its own changes.
    pub scenarios: Vec<Scenario>,
    /// Each searched key with its map.
    pub dimensions: Vec<(String, Dimension)>,
}

impl TrainingSet {
    /// The parameter values at `point` (coordinates), by key.
    pub fn values(&self, point: &[f64]) -> BTreeMap<String, f64> {
        self.dimensions
            .iter()
            .zip(point)
            .map(|((key, dimension), &u)| (key.clone(), dimension.value(u)))
            .collect()
    }

    /// The training scenarios' names.
    pub fn names(&self) -> Vec<String> {
        self.scenarios.iter().map(|s| s.name().to_owned()).collect()
    }
}

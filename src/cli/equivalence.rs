//! `scorbot-sim equivalence`: each scenario on the fast plant against the reference plant
//! (`arm = "chain"` against `arm = "multibody"`), one Markdown table row per scenario, exit 1
//! if any is outside the bands of [`crate::equivalence`].

use std::path::PathBuf;

use super::stdout::outln;
use crate::equivalence::{self, Equivalence};
use crate::scenario::{PlantKind, Scenario};

/// How the comparison ended, for the exit code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EquivalenceOutcome {
    /// Every rapier scenario is within the bands.
    Equivalent,
    /// Some scenario is outside them.
    Differs,
    /// Some scenario could not be loaded or run.
    BadInput,
}

/// Compares every scenario of `files` in turn (one at a time, so the per-step wall times
/// are comparable) and prints the table; scenarios on the ideal plant are listed as skipped.
pub fn equivalence(files: &[PathBuf]) -> EquivalenceOutcome {
    outln!("{}", Equivalence::table_header());
    let mut outcome = EquivalenceOutcome::Equivalent;
    for file in files {
        let scenario = match Scenario::load(file) {
            Ok(scenario) => scenario,
            Err(error) => {
                eprintln!("scorbot-sim: {error}");
                outcome = EquivalenceOutcome::BadInput;
                continue;
            }
        };
        if scenario.spec.plant.kind != PlantKind::Rapier {
            outln!(
                "| {} | skipped: {} | | | | | | | | | |",
                scenario.name(),
                scenario.spec.plant.kind.description()
            );
            continue;
        }
        match equivalence::compare(&scenario) {
            Ok(comparison) => {
                outln!("{}", comparison.table_row());
                if !comparison.failures().is_empty() && outcome == EquivalenceOutcome::Equivalent {
                    outcome = EquivalenceOutcome::Differs;
                }
            }
            Err(error) => {
                eprintln!("scorbot-sim: {}: {error}", file.display());
                outcome = EquivalenceOutcome::BadInput;
            }
        }
    }
    outcome
}

//! A scenario's keys, and a changed copy of it: the same document a sweep variant perturbs,
//! read and written through dotted keys in the file's units, and validated as a file is.

use super::{Scenario, ScenarioError, ScenarioSpec, keys};

impl Scenario {
    /// The scenario as a TOML document: the file as written, every default filled in.
    pub fn document(&self) -> toml::Value {
        // A spec is plain data (numbers, text, tables): it always makes a document.
        toml::Value::try_from(&self.spec).unwrap_or_else(|_| toml::Value::Table(Default::default()))
    }

    /// Every key of the scenario with its value, dotted, in the file's units (`plant.friction`,
    /// `controller.setpoint_kgf`, `workpiece.segments[0].line_mm`), defaults filled in.
    pub fn keys(&self) -> Vec<(String, toml::Value)> {
        keys::flatten(&self.document())
    }

    /// A copy of the scenario with each dotted key set to its value, in order, validated as a
    /// scenario file is: a key the schema does not have, a value of the wrong type or out of
    /// its range is the one-line error a file with that change would give, naming this
    /// scenario's file and the key. The copy keeps this scenario's path (its relative paths
    /// resolve as before).
    pub fn with_changes(&self, changes: &[(String, toml::Value)]) -> Result<Self, ScenarioError> {
        let mut doc = self.document();
        let invalid = |key: &str, message: String| ScenarioError::Invalid {
            path: self.path.clone(),
            key: key.to_owned(),
            message,
        };
        for (key, value) in changes {
            keys::set(&mut doc, key, value.clone()).map_err(|message| invalid(key, message))?;
            // Each change is read back at once, so a wrong one is named, not the last one.
            doc.clone()
                .try_into::<ScenarioSpec>()
                .map_err(|e| invalid(key, one_line(&e.to_string())))?;
        }
        let spec: ScenarioSpec = doc
            .try_into()
            .map_err(|e: toml::de::Error| invalid("scenario", one_line(&e.to_string())))?;
        Self::from_spec(&self.path, spec)
    }
}

/// A parser's message on one line.
fn one_line(message: &str) -> String {
    message
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

//! Dotted keys into a scenario document: `plant.friction`, `controller.feed.max_speed_mm_s`,
//! `workpiece.segments[2].arc_mm`. Sweeps perturb scenarios through them, and the Python
//! package reads and changes scenarios through them, in the file's own units.

/// One step of a dotted key: a table field, optionally indexed into an array.
fn steps(key: &str) -> Vec<(&str, Option<usize>)> {
    key.split('.')
        .map(|part| match part.split_once('[') {
            Some((name, rest)) => (name, rest.trim_end_matches(']').parse().ok()),
            None => (part, None),
        })
        .collect()
}

/// The value at `key` in `doc`, if there is one.
pub fn get<'a>(doc: &'a toml::Value, key: &str) -> Option<&'a toml::Value> {
    let mut value = doc;
    for (name, index) in steps(key) {
        value = value.get(name)?;
        if let Some(i) = index {
            value = value.get(i)?;
        }
    }
    Some(value)
}

/// The number at `key` in `doc` (a float, or an integer as a float), if there is one.
pub fn get_number(doc: &toml::Value, key: &str) -> Option<f64> {
    let value = get(doc, key)?;
    value
        .as_float()
        .or_else(|| value.as_integer().map(|i| i as f64))
}

/// Writes `value` at `key`, creating missing tables and the leaf; an index must name an
/// existing array element. The error says which step of the key does not exist.
pub fn set(doc: &mut toml::Value, key: &str, value: toml::Value) -> Result<(), String> {
    let path = steps(key);
    let mut node = doc;
    for (name, index) in &path {
        let table = node
            .as_table_mut()
            .ok_or_else(|| format!("`{key}`: `{name}` is not inside a table"))?;
        let child = table
            .entry(*name)
            .or_insert_with(|| toml::Value::Table(Default::default()));
        node = match index {
            Some(i) => {
                let len = child.as_array().map_or(0, Vec::len);
                child
                    .as_array_mut()
                    .and_then(|a| a.get_mut(*i))
                    .ok_or_else(|| format!("`{key}`: `{name}` has no element {i} (it has {len})"))?
            }
            None => child,
        };
    }
    *node = value;
    Ok(())
}

/// Writes the number `value` at `key`: rounded to an integer where the document holds an
/// integer there (a seed, a count), a float otherwise.
pub fn set_number(doc: &mut toml::Value, key: &str, value: f64) -> Result<(), String> {
    let leaf = if matches!(get(doc, key), Some(toml::Value::Integer(_))) {
        toml::Value::Integer(value.round() as i64)
    } else {
        toml::Value::Float(value)
    };
    set(doc, key, leaf)
}

/// A fresh document holding, for each of `keys`, its whole value in `doc` (an array key's
/// whole array: `sensor.force_bias_n[0]` takes `sensor.force_bias_n`): the fragment of a
/// scenario that sets those keys as `doc` does. Keys `doc` lacks are left out.
pub fn excerpt<'k>(doc: &toml::Value, keys: impl IntoIterator<Item = &'k str>) -> toml::Value {
    let mut out = toml::Value::Table(Default::default());
    for key in keys {
        let whole = key.split('[').next().unwrap_or(key);
        if let Some(value) = get(doc, whole) {
            // A fresh table takes any key without an index.
            set(&mut out, whole, value.clone()).unwrap_or_default();
        }
    }
    out
}

/// Every leaf of `doc` under its dotted key, in document order: tables are walked into,
/// arrays of tables indexed (`segments[0].line_mm`), and other arrays kept whole as leaves.
pub fn flatten(doc: &toml::Value) -> Vec<(String, toml::Value)> {
    let mut leaves = Vec::new();
    flatten_into(doc, String::new(), &mut leaves);
    leaves
}

fn flatten_into(value: &toml::Value, key: String, leaves: &mut Vec<(String, toml::Value)>) {
    match value {
        toml::Value::Table(table) => {
            for (name, child) in table {
                let child_key = if key.is_empty() {
                    name.clone()
                } else {
                    format!("{key}.{name}")
                };
                flatten_into(child, child_key, leaves);
            }
        }
        toml::Value::Array(items) if !items.is_empty() && items.iter().all(|i| i.is_table()) => {
            for (i, item) in items.iter().enumerate() {
                flatten_into(item, format!("{key}[{i}]"), leaves);
            }
        }
        leaf => leaves.push((key, leaf.clone())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn doc() -> toml::Value {
        toml::from_str(
            "seed = 3\n[plant]\nfriction = 0.2\n[[segments]]\nline_mm = 10.0\n\
             [[segments]]\narc_mm = 5.0\nturn_deg = [90.0, 45.0]\n",
        )
        .unwrap()
    }

    #[test]
    fn get_walks_tables_and_array_elements() {
        let doc = doc();
        assert_eq!(get_number(&doc, "plant.friction"), Some(0.2));
        assert_eq!(get_number(&doc, "segments[1].arc_mm"), Some(5.0));
        assert_eq!(get_number(&doc, "seed"), Some(3.0));
        assert_eq!(get(&doc, "segments[2].arc_mm"), None);
        assert_eq!(get(&doc, "plant.mu"), None);
    }

    #[test]
    fn set_keeps_integers_integral_and_creates_tables() {
        let mut doc = doc();
        set_number(&mut doc, "seed", 7.4).unwrap();
        assert_eq!(get(&doc, "seed"), Some(&toml::Value::Integer(7)));
        set_number(&mut doc, "run.max_duration_s", 12.0).unwrap();
        assert_eq!(get_number(&doc, "run.max_duration_s"), Some(12.0));
        set(&mut doc, "plant.kind", toml::Value::String("ideal".into())).unwrap();
        assert_eq!(
            get(&doc, "plant.kind").and_then(|v| v.as_str()),
            Some("ideal")
        );
    }

    #[test]
    fn set_names_the_missing_step() {
        let mut doc = doc();
        let error = set_number(&mut doc, "segments[4].arc_mm", 1.0).unwrap_err();
        assert_eq!(
            error,
            "`segments[4].arc_mm`: `segments` has no element 4 (it has 2)"
        );
        let error = set_number(&mut doc, "seed.x", 1.0).unwrap_err();
        assert_eq!(error, "`seed.x`: `x` is not inside a table");
    }

    #[test]
    fn flatten_lists_every_leaf_and_reads_back() {
        let doc = doc();
        let leaves = flatten(&doc);
        let keys: Vec<&str> = leaves.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(
            keys,
            [
                "plant.friction",
                "seed",
                "segments[0].line_mm",
                "segments[1].arc_mm",
                "segments[1].turn_deg"
            ]
        );
        for (key, value) in &leaves {
            assert_eq!(get(&doc, key), Some(value), "{key}");
        }
    }
}

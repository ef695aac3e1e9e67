//! Expanding a sweep into its variants, and the files a sweep folder holds:
//!
//! - `sweep.json`: the sweep as planned (its perturbations and pass criterion);
//! - `manifest.jsonl`: one line per variant: index, seed, the perturbed values, its scenario
//!   file and the whole scenario it runs;
//! - `scenarios/<index>.toml`: each variant as a scenario of its own (what `run` replays);
//! - `slurm.sbatch`: an `sbatch --array` script; `hq-job.toml`: a HyperQueue job file.
//!
//! Each variant's draws come from a ChaCha8 stream seeded with the sweep's seed and numbered
//! by the variant's index, so a variant is the same whatever the count and whoever plans it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution as _, Normal};
use serde::{Deserialize, Serialize};

use super::spec::{Apply, Distribution, SweepSpec};
use crate::output::{self, OutputError};
use crate::scenario::{Scenario, ScenarioError, ScenarioSpec, keys};

/// One planned variant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Variant {
    /// Its index, 0 … count − 1 (the array task id).
    pub index: usize,
    /// The seed of its scenario (sensor noise).
    pub seed: u64,
    /// The perturbed keys and the values they got, in the keys' units.
    pub values: BTreeMap<String, f64>,
    /// Its scenario file, relative to the sweep folder.
    pub scenario_file: PathBuf,
    /// The whole scenario it runs.
    pub scenario: ScenarioSpec,
}

/// Why a sweep could not be planned.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// The sweep file or the base scenario is bad input.
    #[error(transparent)]
    Input(#[from] ScenarioError),
    /// A file could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// Plans every variant of `sweep` (read from `sweep_path`): each one validated as a scenario,
/// so a perturbation that leaves a key's range is an error naming the variant's file and the
/// key.
pub fn variants(
    sweep: &SweepSpec,
    sweep_path: &Path,
    dir: &Path,
) -> Result<Vec<Variant>, ScenarioError> {
    let base_path = sweep.base_path(sweep_path);
    let base = match Scenario::load(&base_path) {
        Ok(scenario) => scenario.spec,
        // A base that cannot be read is the sweep file's key to mend: name it, what it says
        // and where that led from the sweep file's folder.
        Err(ScenarioError::Read { source, .. }) => {
            let resolved = resolved(&base_path);
            return Err(invalid(
                sweep_path,
                "base",
                &format!(
                    "{} (relative to the sweep file's folder) is {}: cannot read: {source}",
                    sweep.base.display(),
                    resolved.display()
                ),
            ));
        }
        Err(error) => return Err(error),
    };
    let base_doc = with_set(sweep, sweep_path, &base)?;
    (0..sweep.count)
        .map(|index| {
            let file = dir.join(scenario_file(index));
            draw(sweep, sweep_path, &base_doc, &base, index, &file).map(|(variant, _)| variant)
        })
        .collect()
}

/// Variant `index` of `sweep` (read from `sweep_path`) drawn on `base` in place of the sweep's
/// own base: `base` with the sweep's `[set]` and its perturbations drawn as `plan` draws them
/// for that index (any index, also past the sweep's count). A fresh variant for every episode
/// of a learner (domain randomisation) comes from a fresh index. An error names the sweep
/// file and the variant.
pub fn variant_on(
    sweep: &SweepSpec,
    sweep_path: &Path,
    base: &Scenario,
    index: usize,
) -> Result<Scenario, ScenarioError> {
    let base_doc = with_set(sweep, sweep_path, &base.spec)?;
    draw(sweep, sweep_path, &base_doc, &base.spec, index, &base.path)
        .map(|(_, scenario)| scenario)
        .map_err(|error| {
            // The sweep file is what to mend: name it, and the variant's own error in one line.
            let message = error.to_string();
            let message: Vec<&str> = message.split_whitespace().collect();
            invalid(sweep_path, &format!("variant {index}"), &message.join(" "))
        })
}

/// `base` as a document with the sweep's `[set]` applied.
fn with_set(
    sweep: &SweepSpec,
    sweep_path: &Path,
    base: &ScenarioSpec,
) -> Result<toml::Value, ScenarioError> {
    let mut base_doc = toml::Value::try_from(base).map_err(|e| invalid(sweep_path, "base", &e))?;
    for (key, value) in &sweep.set {
        keys::set(&mut base_doc, key, value.clone())
            .map_err(|message| invalid(sweep_path, &format!("set.{key}"), &message))?;
    }
    Ok(base_doc)
}

/// Draws variant `index` on `base_doc` (the base with the sweep's `[set]`; `base` the base
/// itself, for the variant's description): its seed and perturbed values from the ChaCha8
/// stream `index` of the sweep's seed; with it the scenario it makes, validated at `file` (so
/// no bad variant reaches a cluster).
fn draw(
    sweep: &SweepSpec,
    sweep_path: &Path,
    base_doc: &toml::Value,
    base: &ScenarioSpec,
    index: usize,
    file: &Path,
) -> Result<(Variant, Scenario), ScenarioError> {
    let grids: Vec<usize> = sweep
        .perturbations
        .iter()
        .filter_map(|p| match p.rule() {
            Some((_, Distribution::Grid { steps, .. })) => Some(*steps),
            _ => None,
        })
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(sweep.seed);
    rng.set_stream(index as u64);
    // TOML integers are i64: a seed of 63 bits.
    let seed = rng.next_u64() >> 1;
    let mut doc = base_doc.clone();
    let mut values = BTreeMap::new();
    let mut grid_index = index;
    let mut grid = grids.iter();
    for (i, p) in sweep.perturbations.iter().enumerate() {
        let Some((apply, distribution)) = p.rule() else {
            continue;
        };
        let drawn = match distribution {
            Distribution::Uniform([low, high]) => {
                if low == high {
                    *low
                } else {
                    rng.random_range(*low..=*high)
                }
            }
            Distribution::Normal { mean, sd } => {
                Normal::new(*mean, *sd).map_or(*mean, |normal| normal.sample(&mut rng))
            }
            Distribution::Values(list) => list[rng.random_range(0..list.len())],
            Distribution::Grid { from, to, steps } => {
                let radix = *grid.next().unwrap_or(steps);
                let k = grid_index % radix;
                grid_index /= radix;
                from + (to - from) * k as f64 / (steps - 1) as f64
            }
        };
        let base_key = p.relative_to.as_deref().unwrap_or(&p.key);
        let value = match apply {
            Apply::Set => drawn,
            Apply::Offset | Apply::Scale => {
                let base_value = keys::get_number(&doc, base_key).ok_or_else(|| {
                    invalid(
                        sweep_path,
                        &format!("perturbation[{i}]"),
                        &format!("the base scenario has no number at `{base_key}`"),
                    )
                })?;
                if apply == Apply::Offset {
                    base_value + drawn
                } else {
                    base_value * drawn
                }
            }
        };
        keys::set_number(&mut doc, &p.key, value)
            .map_err(|message| invalid(sweep_path, &format!("perturbation[{i}].key"), &message))?;
        values.insert(p.key.clone(), value);
    }
    let description = variant_description(sweep, index, &values, base);
    let seed_value = toml::Value::Integer(i64::try_from(seed).unwrap_or(i64::MAX));
    for (key, value) in [
        (
            "name",
            toml::Value::String(format!("{}_{index}", sweep.name)),
        ),
        ("description", toml::Value::String(description)),
        ("seed", seed_value),
    ] {
        keys::set(&mut doc, key, value).map_err(|e| invalid(file, key, &e))?;
    }
    let scenario: ScenarioSpec = doc
        .try_into()
        .map_err(|e: toml::de::Error| invalid(file, "scenario", &e))?;
    let validated = Scenario::from_spec(file, scenario.clone())?;
    let variant = Variant {
        index,
        seed,
        values,
        scenario_file: scenario_file(index),
        scenario,
    };
    Ok((variant, validated))
}

/// Plans `sweep` (read from `sweep_path`) into `dir`: its variants, written by [`write`].
pub fn plan(
    sweep: &SweepSpec,
    sweep_path: &Path,
    dir: &Path,
    exe: &Path,
) -> Result<Vec<Variant>, PlanError> {
    let variants = variants(sweep, sweep_path, dir)?;
    write(sweep, &variants, dir, exe)?;
    Ok(variants)
}

/// Writes a sweep's planned `variants` into `dir` (created): each variant's scenario, the
/// manifest, the sweep as planned, the Slurm script and the HyperQueue job file, each whole.
/// Whoever chose the variants (the sweep file's draws, or a tuner's candidates), the folder is
/// one that `run`, `run-one`, `status` and `report` read alike. `exe` is the binary the
/// cluster tasks run.
pub fn write(
    sweep: &SweepSpec,
    variants: &[Variant],
    dir: &Path,
    exe: &Path,
) -> Result<(), OutputError> {
    output::create_dir(&dir.join("scenarios"))?;
    output::create_dir(&dir.join("results"))?;
    output::create_dir(&dir.join("logs"))?;
    for variant in variants {
        let text = toml::to_string(&variant.scenario).unwrap_or_default();
        output::write_atomically(&dir.join(&variant.scenario_file), |out| {
            out.write_all(text.as_bytes())
        })?;
    }
    output::write_atomically(&dir.join(MANIFEST), |out| {
        for variant in variants {
            serde_json::to_writer(&mut *out, variant)?;
            writeln!(out)?;
        }
        Ok(())
    })?;
    output::write_json(&dir.join(SWEEP), sweep)?;
    let dir_abs = std::path::absolute(dir).unwrap_or_else(|_| dir.to_owned());
    output::write_atomically(&dir.join("slurm.sbatch"), |out| {
        out.write_all(slurm_script(&sweep.name, variants.len(), exe, &dir_abs).as_bytes())
    })?;
    output::write_atomically(&dir.join("hq-job.toml"), |out| {
        out.write_all(hq_job(&sweep.name, variants.len(), exe, &dir_abs).as_bytes())
    })
}

/// The manifest's file name in a sweep folder.
pub const MANIFEST: &str = "manifest.jsonl";
/// The planned sweep's file name in a sweep folder.
pub const SWEEP: &str = "sweep.json";

/// Variant `index`'s scenario file, relative to the sweep folder.
pub fn scenario_file(index: usize) -> PathBuf {
    PathBuf::from("scenarios").join(format!("{index}.toml"))
}

/// An `sbatch --array` script running `run-one` for every variant (Slurm sets
/// `SLURM_ARRAY_TASK_ID`); `--requeue` lets Slurm restart a task lost with its node, which
/// `run-one` survives.
pub fn slurm_script(name: &str, count: usize, exe: &Path, dir: &Path) -> String {
    format!(
        "#!/bin/bash\n\
         # Generated by scorbot-sim sweep plan: one array task per variant.\n\
         # Submit with: sbatch slurm.sbatch   (resubmit missing ones with\n\
         # sbatch --array=<indices from `scorbot-sim sweep status`> slurm.sbatch, and ones\n\
         # that could not run with --export=ALL,SCORBOT_SIM_RETRY_FAILED=1 as well)\n\
         #SBATCH --job-name={name}\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --cpus-per-task=1\n\
         #SBATCH --requeue\n\
         #SBATCH --output={logs}/slurm-%A_%a.out\n\
         exec {exe} sweep run-one {dir}\n",
        last = count.saturating_sub(1),
        // #SBATCH lines are not read by a shell: no quoting there.
        logs = dir.join("logs").display(),
        exe = shell_quote(exe),
        dir = shell_quote(dir),
    )
}

/// A HyperQueue job file (`hq job submit-file hq-job.toml`) with one array task per variant
/// (HQ sets `HQ_TASK_ID`); a task lost with its worker is restarted up to `crash_limit`
/// times.
pub fn hq_job(name: &str, count: usize, exe: &Path, dir: &Path) -> String {
    let toml_string = |s: &str| toml::Value::String(s.to_owned()).to_string();
    format!(
        "# Generated by scorbot-sim sweep plan: one array task per variant.\n\
         # Submit with: hq job submit-file hq-job.toml\n\
         name = {name}\n\
         \n\
         [array]\n\
         ids = \"0-{last}\"\n\
         crash_limit = 3\n\
         command = [{exe}, \"sweep\", \"run-one\", {dir}]\n\
         stdout = {stdout}\n\
         stderr = {stderr}\n",
        name = toml_string(name),
        last = count.saturating_sub(1),
        exe = toml_string(&exe.display().to_string()),
        dir = toml_string(&dir.display().to_string()),
        stdout = toml_string(&dir.join("logs/hq-%{TASK_ID}.out").display().to_string()),
        stderr = toml_string(&dir.join("logs/hq-%{TASK_ID}.err").display().to_string()),
    )
}

/// `path` quoted for a POSIX shell.
fn shell_quote(path: &Path) -> String {
    format!("'{}'", path.display().to_string().replace('\'', "'\\''"))
}

/// What variant `index` of `sweep` is: the values it drew, then the base it varies, so the
/// variant's own file does not describe the base's settings as its own.
fn variant_description(
    sweep: &SweepSpec,
    index: usize,
    values: &BTreeMap<String, f64>,
    base: &ScenarioSpec,
) -> String {
    let drawn: Vec<String> = values
        .iter()
        .map(|(key, value)| format!("{key} = {value}"))
        .collect();
    format!(
        "sweep {}, variant {index} of {}: {}; otherwise its base {} ({})",
        sweep.name,
        sweep.count,
        if drawn.is_empty() {
            "nothing drawn".to_owned()
        } else {
            drawn.join(", ")
        },
        base.name,
        base.description
    )
}

/// `path` made absolute, its `..` folded away as written (the file need not exist).
fn resolved(path: &Path) -> PathBuf {
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_owned());
    let mut folded = PathBuf::new();
    for part in absolute.components() {
        match part {
            std::path::Component::ParentDir => {
                folded.pop();
            }
            std::path::Component::CurDir => {}
            other => folded.push(other),
        }
    }
    folded
}

fn invalid(path: &Path, key: &str, message: &dyn std::fmt::Display) -> ScenarioError {
    ScenarioError::Invalid {
        path: path.to_owned(),
        key: key.to_owned(),
        message: message.to_string(),
    }
}

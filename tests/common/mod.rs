//! Helpers shared by the integration tests that drive the binary or write files. Each test
//! crate uses its own subset.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// What `run` writes for Fig. 8 (and `score`, and a user's program through `main_with`):
/// the trace, the metrics, its two figures and the recording.
pub const FIG08_OUTPUTS: [&str; 5] = [
    "trace.csv",
    "metrics.json",
    "path.png",
    "force.png",
    "recording.rrd",
];

/// Runs the `scorbot-sim` binary with `args` from the crate's root.
pub fn scorbot(args: &[&str]) -> Output {
    scorbot_in(Path::new(env!("CARGO_MANIFEST_DIR")), args)
}

/// Runs the `scorbot-sim` binary with `args` from the folder `dir`, as a user would from
/// their own folder.
pub fn scorbot_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_scorbot-sim"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

/// `scorbot-sim run SCENARIO --no-rrd --out OUT` from the crate's root: a run's every output
/// but the recording.
pub fn run_without_recording(scenario: impl AsRef<Path>, out: impl AsRef<Path>) -> Output {
    let (scenario, out) = (scenario.as_ref(), out.as_ref());
    scorbot(&[
        "run",
        scenario.to_str().unwrap(),
        "--no-rrd",
        "--out",
        out.to_str().unwrap(),
    ])
}

/// The shipped scenario `scenarios/<name>.toml` with each dotted key set to its value, as a
/// sweep or the Python package changes it (validated as a file is).
pub fn shipped_scenario(
    name: &str,
    changes: &[(&str, toml::Value)],
) -> scorbot_sim::scenario::Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(format!("{name}.toml"));
    let changes: Vec<(String, toml::Value)> = changes
        .iter()
        .map(|(key, value)| ((*key).to_owned(), value.clone()))
        .collect();
    scorbot_sim::scenario::Scenario::load(&path)
        .unwrap()
        .with_changes(&changes)
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// A TOML float, for a scenario change.
pub fn float(value: f64) -> toml::Value {
    toml::Value::Float(value)
}

/// A TOML string, for a scenario change.
pub fn text(value: &str) -> toml::Value {
    toml::Value::String(value.to_owned())
}

/// An empty scratch folder for one test, under this test crate's own folder.
pub fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(env!("CARGO_CRATE_NAME"))
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The TOML files of the repository's folder `folder` (`scenarios`, `tunings`, …), sorted:
/// what a test runs "every one of".
pub fn toml_files(folder: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(folder);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|entry| entry.unwrap().path())
        .filter(|path| path.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

/// The names of the files in `dir`, hidden ones included, sorted.
pub fn file_names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|entry| entry.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// Writes the sweep file `<name>.toml` into `dir`: `count` variants of Fig. 8 on the ideal
/// plant, its stiffness scaled by a draw from 0.9–1.1, with its base scenario `base.toml`
/// beside it. Returns the sweep file.
pub fn ideal_fig08_sweep(dir: &Path, name: &str, count: usize, seed: u64) -> PathBuf {
    let base = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/fig08_path.toml"),
    )
    .unwrap()
    .replace("kind = \"rapier\"", "kind = \"ideal\"");
    std::fs::write(dir.join("base.toml"), base).unwrap();
    let sweep = dir.join(format!("{name}.toml"));
    std::fs::write(
        &sweep,
        format!(
            "name = \"{name}\"\nbase = \"base.toml\"\ncount = {count}\nseed = {seed}\n\
             [[perturbation]]\nkey = \"plant.stiffness_n_per_mm\"\nscale = {{ uniform = [0.9, 1.1] }}\n"
        ),
    )
    .unwrap();
    sweep
}

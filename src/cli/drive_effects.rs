//! `scorbot-sim drive-effects`: the scenario's law on the ideal arm, with each effect of a
//! `[drive]` preset alone and with the whole preset ([`crate::drive_effects`]): the table
//! printed, and written as effects.md and effects.json.

use std::path::{Path, PathBuf};

use super::stdout::outln;
use crate::drive_effects::{effects, table};
use crate::output;
use crate::scenario::{DrivePreset, Scenario};

/// `drive-effects`' arguments.
#[derive(Debug, clap::Args)]
pub struct DriveEffectsArgs {
    /// The scenario file (TOML); its own `[drive]` table is replaced row by row.
    scenario: PathBuf,
    /// The preset whose effects are taken one by one (a `drive.preset` name).
    #[arg(long, default_value = "scorbot_er7_pc")]
    preset: String,
    /// Output folder. Default: runs/<scenario name>_drive_effects/.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads. Default: the available cores.
    #[arg(long)]
    jobs: Option<usize>,
}

/// Runs `drive-effects` on `--jobs` threads (default `cores`); an error is bad input, in one
/// line.
pub fn drive_effects(args: &DriveEffectsArgs, cores: usize) -> Result<(), String> {
    let scenario = Scenario::load(&args.scenario).map_err(|e| e.to_string())?;
    let preset: DrivePreset = toml::Value::String(args.preset.clone())
        .try_into()
        .map_err(|e: toml::de::Error| format!("--preset {}: {}", args.preset, e.message()))?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("runs").join(format!("{}_drive_effects", scenario.name())));
    let rows = effects(&scenario, preset, args.jobs.unwrap_or(cores));
    let markdown = table(&rows);
    let write = || -> Result<Vec<PathBuf>, output::OutputError> {
        output::create_dir(&dir)?;
        let md = dir.join("effects.md");
        output::write_atomically(&md, |out| out.write_all(markdown.as_bytes()))?;
        let json = dir.join("effects.json");
        output::write_json(&json, &rows)?;
        Ok(vec![md, json])
    };
    let files = write().map_err(|e| e.to_string())?;
    outln!(
        "scenario {} ({} law): each effect of the {} arm alone, then all of it",
        scenario.name(),
        scenario.controller.law().name(),
        preset.key()
    );
    outln!("{markdown}");
    outln!("  outputs in {}:", dir.display());
    for file in files {
        outln!(
            "    {}",
            file.file_name().unwrap_or_default().to_string_lossy()
        );
    }
    Ok(())
}

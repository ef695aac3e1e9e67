//! `scorbot-sim qualify`: trace the scenario's ring gauge, fit the probe, write
//! `qualification.json` and print what it found.

use std::path::Path;

use crate::output::{self, OutputError};
use crate::qualify::{self, QualifyError};
use crate::scenario::{QualificationRecord, Scenario};

/// Why `qualify` wrote nothing.
#[derive(Debug, thiserror::Error)]
pub enum QualifyCommandError {
    /// The gauge, the scenario or the fit.
    #[error(transparent)]
    Qualify(#[from] QualifyError),
    /// The output folder or file.
    #[error(transparent)]
    Output(#[from] OutputError),
}

impl QualifyCommandError {
    /// Whether the input was at fault (exit 2) rather than the qualification (exit 1).
    pub fn is_bad_input(&self) -> bool {
        match self {
            Self::Qualify(error) => error.is_bad_input(),
            Self::Output(_) => true,
        }
    }
}

/// Qualifies the probe of `scenario` and writes `<dir>/qualification.json`.
pub fn qualify(
    scenario: &Scenario,
    dir: &Path,
) -> Result<QualificationRecord, QualifyCommandError> {
    let record = qualify::qualify(scenario)?;
    output::create_dir(dir)?;
    let file = dir.join("qualification.json");
    output::write_json(&file, &record)?;
    print(&record, &file);
    Ok(record)
}

fn print(record: &QualificationRecord, file: &Path) {
    println!(
        "qualified on a {} mm ring gauge at {:?} kgf, {} samples (fit residual RMS {:.4} mm):",
        record.ring_gauge_diameter_mm, record.setpoints_kgf, record.samples, record.residual_rms_mm
    );
    println!(
        "  tool radius   {:.4} mm ± {:.4} mm (believed {} mm)",
        record.tool_radius_mm, record.tool_radius_std_error_mm, record.believed_radius_mm
    );
    println!(
        "  stiffness     {:.4} N/mm ± {:.4} N/mm",
        record.stiffness_n_per_mm, record.stiffness_std_error_n_per_mm
    );
    if let Some(truth) = &record.truth {
        println!(
            "  against the simulator's truth: radius {:+.2} µm, stiffness {:+.3} %",
            truth.tool_radius_error_um, truth.stiffness_error_percent
        );
    }
    println!("  written to {}", file.display());
}

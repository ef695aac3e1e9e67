//! Scenario files: the TOML schema (the *model* of a run: what the world is and how the
//! controller is set), its defaults, and validation with one-line errors that name the file
//! and the key.
//!
//! Keys carry their unit when it is not SI-obvious (`radius_mm`, `setpoint_kgf`,
//! `rate_hz`); values are converted to SI on loading. Unknown keys are rejected.

mod changes;
mod controller_spec;
mod drive_spec;
mod error;
pub mod keys;
mod qualification_spec;
mod ranges;
mod report_spec;
mod sensor_spec;

use std::path::{Path, PathBuf};

use nalgebra::{Point2, Point3};
use serde::{Deserialize, Serialize};

use crate::controller::{
    BoxedController, NormalSource, PathSmoothing, RadiusCompensation, RejectionFilter,
    RejectionFilterConfig, TrackingController,
};
use crate::robot::UrdfSource;
use crate::sensor::SensorConfig;
use crate::workpiece::{Workpiece, WorkpieceSpec};
use crate::world::{ArmPlant, DriveConfig, ToolPosition, WorldConfig};

pub use controller_spec::{
    AdmittanceSpec, ControllerSpec, ControllerSpecError, DirectionSpec, FeedSpec,
    FrictionCompensationSpec, FuzzySetsSpec, LawKind, LoopClosureSpec, PiSpec, StiffnessSourceSpec,
};
pub use drive_spec::{DrivePreset, DriveSpec};
pub use error::ScenarioError;
pub(crate) use error::read_toml;
pub use qualification_spec::{
    OTHER_TOOL_MM, QUALIFICATION_FORMAT, QualificationRecord, QualificationSpec, QualificationTruth,
};
pub use ranges::{KeyRange, RANGES, range_of};
pub use report_spec::{FigureKind, ReportSpec};
pub use sensor_spec::SensorSpec;

/// A scenario file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    /// Short name, used for the output folder (`runs/<name>/`): letters, digits, `_`, `.`
    /// and `-`, not starting with a dot.
    pub name: String,
    /// What the scenario replays.
    #[serde(default)]
    pub description: String,
    /// Seed of every random stream of the run (sensor noise). Default 0.
    #[serde(default)]
    pub seed: u64,
    /// The part and where it sits.
    pub workpiece: WorkpieceSpec,
    /// The probe.
    #[serde(default)]
    pub tool: ToolSpec,
    /// The tracking controller.
    #[serde(default)]
    pub controller: ControllerSpec,
    /// The ideal spring plant's contact.
    #[serde(default)]
    pub plant: PlantSpec,
    /// The wrist sensor's signal chain (with `plant.sensor = "realistic"`).
    #[serde(default)]
    pub sensor: SensorSpec,
    /// The real arm's latency and joint drives (none: the ideal arm).
    #[serde(default, skip_serializing_if = "DriveSpec::is_ideal")]
    pub drive: DriveSpec,
    /// Start and limits of the run.
    #[serde(default)]
    pub run: RunSpec,
    /// What the report shows.
    #[serde(default)]
    pub report: ReportSpec,
    /// The ring gauge `scorbot-sim qualify` (and a sweep's `qualify`) traces the probe on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub qualification: Option<QualificationSpec>,
}

/// `[tool]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ToolSpec {
    /// Radius of the spherical probe, mm. Default 5 (the paper's).
    pub radius_mm: f64,
    /// Height at which the tool runs: the probe centre above the pocket floor, mm. It must
    /// keep the probe off the floor (above its radius) and below the top of the wall.
    /// Default 10.
    pub centre_height_mm: f64,
    /// The radius radius compensation assumes, mm: a calibration, which may be off from the
    /// probe's true `radius_mm`. Default: the true radius.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub calibrated_radius_mm: Option<f64>,
    /// A `qualification.json` (relative to the scenario file's folder) whose radius and
    /// stiffness the rig believes instead of `calibrated_radius_mm` and
    /// `plant.calibrated_stiffness_n_per_mm` (give one or the other).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub qualification: Option<PathBuf>,
}

impl Default for ToolSpec {
    fn default() -> Self {
        Self {
            radius_mm: 5.0,
            centre_height_mm: 10.0,
            calibrated_radius_mm: None,
            qualification: None,
        }
    }
}

/// Which plant the controller drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PlantKind {
    /// The rapier world: the arm from its URDF, servos, the sensor flexure, the wall.
    #[default]
    Rapier,
    /// The ideal spring plant: a kinematic tool and F = k·X against the exact wall.
    Ideal,
}

impl PlantKind {
    /// The value of `plant.kind` that selects it, as reports name it.
    pub fn key(self) -> &'static str {
        match self {
            Self::Rapier => "rapier",
            Self::Ideal => "ideal",
        }
    }

    /// What it is, in a few words, for people.
    pub fn description(self) -> &'static str {
        match self {
            Self::Rapier => "rapier world",
            Self::Ideal => "ideal spring plant",
        }
    }
}

/// Which sensor signal chain the rapier world uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SensorKind {
    /// Bias, drift, amplifier low-pass, 1 kHz sampling, noise, saturation, 0.01 kgf
    /// quantisation, tare, as the `[sensor]` table sets them.
    #[default]
    Realistic,
    /// The flexure's force exactly, every physics step.
    Ideal,
}

impl SensorKind {
    /// The value of `plant.sensor` that selects it.
    pub fn key(self) -> &'static str {
        match self {
            Self::Realistic => "realistic",
            Self::Ideal => "ideal",
        }
    }
}

/// `[plant]`: what the controller drives.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantSpec {
    /// `rapier` or `ideal`. Default `rapier`.
    pub kind: PlantKind,
    /// The compliance in the loop, N/mm: the sensor flexure in the rapier world, the contact
    /// in the ideal plant. Default 5 (5 kN/m).
    pub stiffness_n_per_mm: f64,
    /// The stiffness the controller believes, N/mm: a calibration, which may be off from the
    /// true `stiffness_n_per_mm`. Radius compensation takes out its compliance, and the fuzzy
    /// sets are scaled to it. Default: the true stiffness.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub calibrated_stiffness_n_per_mm: Option<f64>,
    /// The calibration's standard error, N/mm, when it states one (a qualification does).
    /// With `controller.stiffness = "estimated"` the online estimate is then weighted with
    /// the calibration by their inverse variances instead of replacing it. Default: none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub calibrated_stiffness_std_error_n_per_mm: Option<f64>,
    /// Coulomb friction coefficient μ between the probe and the wall (one coefficient: no
    /// static/dynamic split). Default 0 (the paper's frictionless contact).
    pub friction: f64,
    /// The arm's URDF, relative to the scenario file's folder. Default: the SCORBOT-ER VII
    /// the binary ships (`assets/scorbot_er7.urdf`, compiled in).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub urdf: Option<PathBuf>,
    /// Longest physics step of the rapier world, ms: each control period is split into the
    /// fewest equal steps no longer than this. Default 1.
    pub physics_step_ms: f64,
    /// Solver substeps per physics step (rapier's `num_solver_iterations`). Default 1.
    pub solver_substeps: usize,
    /// Constraint-solver iterations per substep (rapier's `num_internal_pgs_iterations`).
    /// Default: the arm plant's ([`ArmPlant::default_solver_iterations`]: 4 for `chain`,
    /// 20 for `multibody`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub solver_iterations: Option<usize>,
    /// `realistic` or `ideal`. Default `realistic`.
    pub sensor: SensorKind,
    /// The rapier world's arm: `chain` (its dynamics in fixed-size code, the contact in
    /// rapier) or `multibody` (the reference: the whole rig in rapier). Default `chain`.
    pub arm: ArmPlant,
    /// What the measured tool-centre position is: `encoders` (the arm's, the flexure's F/k
    /// from the probe) or `probe` (the probe's own centre: the plant reports it, and radius
    /// compensation takes no compliance out; `score` reads a trace of another simulator or
    /// of a cell that tracks the probe so). Default `encoders`.
    #[serde(skip_serializing_if = "is_default")]
    pub tool_position: ToolPosition,
}

fn is_default<T: Default + PartialEq>(value: &T) -> bool {
    *value == T::default()
}

impl Default for PlantSpec {
    fn default() -> Self {
        Self {
            kind: PlantKind::Rapier,
            stiffness_n_per_mm: 5.0,
            calibrated_stiffness_n_per_mm: None,
            calibrated_stiffness_std_error_n_per_mm: None,
            friction: 0.0,
            urdf: None,
            physics_step_ms: 1.0,
            solver_substeps: WorldConfig::DEFAULT_SOLVER_SUBSTEPS,
            solver_iterations: None,
            sensor: SensorKind::Realistic,
            arm: ArmPlant::Chain,
            tool_position: ToolPosition::Encoders,
        }
    }
}

/// `[run]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunSpec {
    /// Tool-centre start, workpiece frame, mm: in free space inside the pocket.
    /// Default `[60, 25]`.
    pub start_mm: [f64; 2],
    /// The run ends (not completed) after this much simulated time, s. Default 300.
    pub max_duration_s: f64,
}

impl Default for RunSpec {
    fn default() -> Self {
        Self {
            start_mm: [60.0, 25.0],
            max_duration_s: 300.0,
        }
    }
}

/// A validated scenario, in SI units: everything a run needs, and nothing it does.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Where it was read from.
    pub path: PathBuf,
    /// The arm's URDF (rapier world and recording).
    pub urdf: UrdfSource,
    /// The file as written (after defaults), for reports and the controller.
    pub spec: ScenarioSpec,
    /// The part, validated, with its exact geometry.
    pub workpiece: Workpiece,
    /// Probe radius, m.
    pub tool_radius_m: f64,
    /// Probe-centre height above the pocket floor, m.
    pub tool_centre_height_m: f64,
    /// Stiffness of the compliance in the loop (flexure or ideal contact), N/m.
    pub stiffness_n_per_m: f64,
    /// Physics step of the rapier world, s.
    pub physics_step_s: f64,
    /// Tool-centre start, workpiece frame, m.
    pub start_t: Point2<f64>,
    /// Simulated-time limit, s.
    pub max_duration_s: f64,
    /// The controller as the scenario sets it, before its first update (clone it per run).
    pub controller: TrackingController,
    /// With `report.compare_laws`: the same settings with the other step law.
    pub compared_controller: Option<TrackingController>,
    /// The realistic sensor's signal chain, SI units.
    pub sensor: SensorConfig,
    /// The interface's latency and the arm's joint drives, SI units.
    pub drive: DriveConfig,
    /// The rejection filter for the recorded path, set for the controller's direction and
    /// contact threshold.
    pub filter: RejectionFilter,
    /// Radius compensation of the recorded path: the calibrated probe radius and compliance
    /// 1/k (`tool.calibrated_radius_mm`, `plant.calibrated_stiffness_n_per_mm`; by default the
    /// true ones; no compliance when the measured positions are the probe's own,
    /// `plant.tool_position = "probe"`).
    pub compensation: RadiusCompensation,
    /// The contact stiffness the rig believes, N/m (`plant.calibrated_stiffness_n_per_mm` or
    /// a qualification's; by default the true one): what the controller's sets are scaled to
    /// and, with the encoders' positions, the compliance the compensation takes out.
    pub believed_stiffness_n_per_m: f64,
}

impl Scenario {
    /// Reads, parses and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Read {
            path: path.to_owned(),
            source,
        })?;
        Self::from_toml(path, &text)
    }

    /// Parses and validates scenario text; `path` names it in errors.
    pub fn from_toml(path: &Path, text: &str) -> Result<Self, ScenarioError> {
        let spec: ScenarioSpec =
            toml::from_str(text).map_err(|e| ScenarioError::parse(path, text, &e))?;
        Self::from_spec(path, spec)
    }

    /// Validates a parsed scenario.
    pub fn from_spec(path: &Path, spec: ScenarioSpec) -> Result<Self, ScenarioError> {
        let invalid = |key: &str, message: String| ScenarioError::Invalid {
            path: path.to_owned(),
            key: key.to_owned(),
            message,
        };
        check_name(&spec.name).map_err(|message| invalid("name", message))?;
        ranges::check(&spec).map_err(|(key, message)| invalid(&key, message))?;
        let positive = |key: &str, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(value)
            } else {
                Err(invalid(key, format!("{value} must be a finite number > 0")))
            }
        };
        let tool_radius_m = positive("tool.radius_mm", spec.tool.radius_mm)? * 1e-3;
        let stiffness_n_per_m =
            positive("plant.stiffness_n_per_mm", spec.plant.stiffness_n_per_mm)? * 1e3;
        // What the controller and the compensation believe: the calibrations, by default the
        // true values (the ranges check them).
        let mut calibrated_stiffness_n_per_m = spec
            .plant
            .calibrated_stiffness_n_per_mm
            .map_or(stiffness_n_per_m, |k| k * 1e3);
        let mut calibrated_stiffness_std_error = spec
            .plant
            .calibrated_stiffness_std_error_n_per_mm
            .map(|e| e * 1e3);
        let mut calibrated_radius_m = spec
            .tool
            .calibrated_radius_mm
            .map_or(tool_radius_m, |r| r * 1e-3);
        if let Some(file) = &spec.tool.qualification {
            let both = |key: &str| {
                invalid(
                    "tool.qualification",
                    format!("give either tool.qualification or {key}, not both"),
                )
            };
            if spec.tool.calibrated_radius_mm.is_some() {
                return Err(both("tool.calibrated_radius_mm"));
            }
            if spec.plant.calibrated_stiffness_n_per_mm.is_some() {
                return Err(both("plant.calibrated_stiffness_n_per_mm"));
            }
            if spec.plant.calibrated_stiffness_std_error_n_per_mm.is_some() {
                return Err(both("plant.calibrated_stiffness_std_error_n_per_mm"));
            }
            let file = path.parent().unwrap_or(Path::new("")).join(file);
            let record = QualificationRecord::read(&file)
                .and_then(|r| {
                    r.check_fits(&file, &rig_name(&spec.plant), calibrated_radius_m * 1e3)
                        .map(|()| r)
                })
                .map_err(|message| invalid("tool.qualification", message))?;
            calibrated_radius_m = record.tool_radius_mm * 1e-3;
            calibrated_stiffness_n_per_m = record.stiffness_n_per_mm * 1e3;
            calibrated_stiffness_std_error = Some(record.stiffness_std_error_n_per_mm * 1e3);
        }
        let max_duration_s = positive("run.max_duration_s", spec.run.max_duration_s)?;
        let physics_step_s = positive("plant.physics_step_ms", spec.plant.physics_step_ms)? * 1e-3;
        for (key, count) in [
            ("plant.solver_substeps", Some(spec.plant.solver_substeps)),
            ("plant.solver_iterations", spec.plant.solver_iterations),
        ]
        .into_iter()
        .filter_map(|(key, count)| Some((key, count?)))
        {
            if !(1..=WorldConfig::MAX_SOLVER_ITERATIONS).contains(&count) {
                return Err(invalid(
                    key,
                    format!(
                        "{count} must be between 1 and {}",
                        WorldConfig::MAX_SOLVER_ITERATIONS
                    ),
                ));
            }
        }
        let sensor = spec
            .sensor
            .to_config()
            .map_err(|(key, message)| invalid(&key, message))?;
        let drive = match (spec.plant.kind, spec.plant.arm) {
            (PlantKind::Ideal, _) => spec.drive.to_config(false, "the ideal plant"),
            (PlantKind::Rapier, ArmPlant::Multibody) => spec
                .drive
                .to_config(false, "the multibody reference (plant.arm = \"multibody\")"),
            (PlantKind::Rapier, ArmPlant::Chain) => spec.drive.to_config(true, "the chain arm"),
        }
        .map_err(|(key, message)| invalid(&key, message))?;
        let [sx, sy] = spec.run.start_mm;
        if !(sx.is_finite() && sy.is_finite()) {
            return Err(invalid("run.start_mm", "must be finite numbers".into()));
        }
        let controller = spec
            .controller
            .build(calibrated_stiffness_n_per_m)
            .map_err(|e| invalid(&format!("controller.{}", e.key), e.message))?;
        check_run_length(&spec, physics_step_s)
            .map_err(|message| invalid("run.max_duration_s", message))?;
        let compared_controller = if spec.report.compare_laws {
            let other = ControllerSpec {
                law: spec.controller.law.compared(),
                ..spec.controller.clone()
            };
            Some(
                other
                    .build(calibrated_stiffness_n_per_m)
                    .map_err(|e| invalid(&format!("controller.{}", e.key), e.message))?,
            )
        } else {
            None
        };
        let filter = RejectionFilter::new(RejectionFilterConfig {
            direction: controller.config().direction,
            contact_threshold_n: controller.config().contact_threshold_n,
            ..RejectionFilterConfig::default()
        })
        .map_err(|e| invalid("controller.contact_threshold_n", e.to_string()))?;
        let workpiece = spec.workpiece.build(tool_radius_m).map_err(|e| {
            let field = e.field_path();
            let text = e.to_string();
            let message = text
                .strip_prefix(&format!("{field}: "))
                .unwrap_or(&text)
                .to_owned();
            invalid(&format!("workpiece.{field}"), message)
        })?;
        let tool_centre_height_m =
            positive("tool.centre_height_mm", spec.tool.centre_height_mm)? * 1e-3;
        if tool_centre_height_m <= tool_radius_m || tool_centre_height_m >= workpiece.wall_height()
        {
            return Err(invalid(
                "tool.centre_height_mm",
                format!(
                    "{} mm must lie between the probe radius ({} mm, clear of the floor) and the wall height ({} mm)",
                    spec.tool.centre_height_mm,
                    spec.tool.radius_mm,
                    workpiece.wall_height() * 1e3
                ),
            ));
        }
        let start_t = Point2::new(sx, sy) * 1e-3;
        let clearance = -workpiece.contour().signed_distance(start_t);
        if clearance < tool_radius_m {
            return Err(invalid(
                "run.start_mm",
                format!(
                    "the tool must start in free space inside the pocket, {:.3} mm clear of the wall; it is {:.3} mm from it",
                    tool_radius_m * 1e3,
                    clearance * 1e3
                ),
            ));
        }
        validate_report(&spec.report, &workpiece)
            .map_err(|(key, message)| invalid(key, message))?;
        let normal = match spec.controller.friction_compensation {
            FrictionCompensationSpec::None => NormalSource::Force,
            FrictionCompensationSpec::Velocity => NormalSource::Controller,
            FrictionCompensationSpec::Estimated => NormalSource::IdentifiedFriction {
                direction: controller.config().direction,
            },
        };
        let stiffness = spec.controller.stiffness.into();
        // Between the probe's own position and the contact there is no compliance.
        let compliance_m_per_n = match spec.plant.tool_position {
            ToolPosition::Encoders => 1.0 / calibrated_stiffness_n_per_m,
            ToolPosition::Probe => 0.0,
        };
        if spec.plant.tool_position == ToolPosition::Probe
            && spec.controller.stiffness == StiffnessSourceSpec::Estimated
        {
            return Err(invalid(
                "controller.stiffness",
                "\"estimated\" reads the stiffness off the measured position's give under the force; with plant.tool_position = \"probe\" the position has none".to_owned(),
            ));
        }
        let path_smoothing = PathSmoothing::new(spec.controller.path_smoothing_s)
            .map_err(|e| invalid("controller.path_smoothing_s", e.to_string()))?;
        let urdf = match &spec.plant.urdf {
            None => UrdfSource::Bundled,
            Some(file) => UrdfSource::File(path.parent().unwrap_or(Path::new("")).join(file)),
        };
        Ok(Self {
            path: path.to_owned(),
            urdf,
            spec,
            workpiece,
            tool_radius_m,
            tool_centre_height_m,
            stiffness_n_per_m,
            physics_step_s,
            start_t,
            max_duration_s,
            controller,
            compared_controller,
            sensor,
            drive,
            filter,
            compensation: RadiusCompensation {
                tool_radius_m: calibrated_radius_m,
                compliance_m_per_n,
                normal,
                stiffness,
                stiffness_std_error_n_per_m: calibrated_stiffness_std_error,
                path_smoothing,
            },
            believed_stiffness_n_per_m: calibrated_stiffness_n_per_m,
        })
    }

    /// Every controller the scenario runs, fresh: the configured one, then the compared one.
    pub fn controllers(&self) -> Vec<BoxedController> {
        std::iter::once(&self.controller)
            .chain(&self.compared_controller)
            .map(|controller| Box::new(controller.clone()) as BoxedController)
            .collect()
    }

    /// The scenario's control period, s (`controller.rate_hz`).
    pub fn period_s(&self) -> f64 {
        self.controller.config().period_s
    }

    /// The scenario's contact-force set point, N (`controller.setpoint_kgf`).
    pub fn setpoint_n(&self) -> f64 {
        self.controller.config().setpoint_n
    }

    /// The scenario's name.
    pub fn name(&self) -> &str {
        &self.spec.name
    }

    /// The rapier world as the scenario sets it: the URDF, the probe of the scenario's tool,
    /// the physics step, the flexure of the scenario's stiffness (ζ 0.7), the sensor chain
    /// (the `[sensor]` table's, or ideal and sampled at the faster of the physics and control
    /// rates), the seed, and 1 s of settling before the tare.
    pub fn world_config(&self) -> WorldConfig {
        self.world_config_on(self.spec.plant.arm)
    }

    /// [`Self::world_config`] with `arm` carrying the arm, whatever the scenario says, and that
    /// plant's solver iterations unless the scenario sets them: the same scenario on the other
    /// plant.
    pub fn world_config_on(&self, arm: ArmPlant) -> WorldConfig {
        let plant = &self.spec.plant;
        let period = self.period_s();
        WorldConfig {
            urdf: self.urdf.clone(),
            arm,
            tool_radius_m: self.tool_radius_m,
            friction: plant.friction,
            physics_step_s: self.physics_step_s,
            solver_substeps: plant.solver_substeps,
            solver_iterations: plant
                .solver_iterations
                .unwrap_or_else(|| arm.default_solver_iterations()),
            flexure_stiffness_n_per_m: self.stiffness_n_per_m,
            flexure_damping_ratio: 0.7,
            sensor: match plant.sensor {
                SensorKind::Realistic => self.sensor,
                SensorKind::Ideal => SensorConfig::ideal(1.0 / self.physics_step_s.min(period)),
            },
            seed: self.spec.seed,
            settle_s: 1.0,
            tare: self.spec.sensor.tare,
            tool_position: plant.tool_position,
            drive: if arm == self.spec.plant.arm {
                self.drive
            } else {
                DriveConfig {
                    joints: None,
                    ..self.drive
                }
            },
        }
    }

    /// The tool-centre start in the task frame, at the scenario's tool height, m.
    pub fn tool_start_t(&self) -> Point3<f64> {
        Point3::new(self.start_t.x, self.start_t.y, self.tool_centre_height_m)
    }
}

/// The most control periods a run may take: the trace holds one row per period.
pub const MAX_CONTROL_PERIODS: f64 = 1.0e6;
/// The most physics steps a run may take (about five minutes of this machine's rapier world).
pub const MAX_PHYSICS_STEPS: f64 = 1.0e7;

/// Checks the counts the run's length derives, before anything is allocated or run: control
/// periods (trace rows) and, on the rapier world, physics steps.
fn check_run_length(spec: &ScenarioSpec, physics_step_s: f64) -> Result<(), String> {
    let duration = spec.run.max_duration_s;
    let periods = (duration * spec.controller.rate_hz).ceil();
    if periods > MAX_CONTROL_PERIODS {
        return Err(format!(
            "{duration} s at {} Hz is {periods} control periods, more than the {MAX_CONTROL_PERIODS} a run may record; shorten the run or lower controller.rate_hz",
            spec.controller.rate_hz
        ));
    }
    // Each period is split into the fewest equal steps no longer than the physics step.
    let steps_per_period = (1.0 / (spec.controller.rate_hz * physics_step_s) - 1e-9)
        .ceil()
        .max(1.0);
    let steps = periods * steps_per_period;
    if spec.plant.kind == PlantKind::Rapier && steps > MAX_PHYSICS_STEPS {
        return Err(format!(
            "{duration} s at a {} ms physics step is {steps} physics steps, more than the {MAX_PHYSICS_STEPS} a run may take; shorten the run or lengthen plant.physics_step_ms",
            spec.plant.physics_step_ms
        ));
    }
    Ok(())
}

/// A scenario (or sweep) name must be a safe file name: it names an output folder.
pub(crate) fn check_name(name: &str) -> Result<(), String> {
    let safe = |c: char| c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '-');
    if name.is_empty() {
        Err("must not be empty".to_owned())
    } else if name.len() > 100 {
        Err(format!("is {} characters long; at most 100", name.len()))
    } else if name.starts_with('.') {
        Err(format!("`{name}` must not start with a dot"))
    } else if let Some(c) = name.chars().find(|&c| !safe(c)) {
        Err(format!(
            "`{}` has the character {c:?}; a name may hold only letters, digits, `_`, `.` and `-` (it names the output folder)",
            name.escape_default()
        ))
    } else {
        Ok(())
    }
}

/// Checks the `[report]` table against the workpiece: the `feature` figure needs a feature
/// the workpiece has. Returns the offending key and the message.
fn validate_report(
    report: &ReportSpec,
    workpiece: &Workpiece,
) -> Result<(), (&'static str, String)> {
    let names: Vec<&str> = workpiece
        .contour()
        .features()
        .iter()
        .map(|f| f.name.as_str())
        .collect();
    if !(report.feature_margin_s.is_finite() && report.feature_margin_s >= 0.0) {
        return Err((
            "report.feature_margin_s",
            format!("{} must be a finite number >= 0", report.feature_margin_s),
        ));
    }
    match (
        &report.feature,
        report.figures.contains(&FigureKind::Feature),
    ) {
        (Some(feature), _) if !names.contains(&feature.as_str()) => Err((
            "report.feature",
            format!(
                "`{feature}` is not a feature of this workpiece (it has: {})",
                if names.is_empty() {
                    "none".to_owned()
                } else {
                    names.join(", ")
                }
            ),
        )),
        (None, true) => Err((
            "report.feature",
            "the `feature` figure needs the feature's name".to_owned(),
        )),
        _ => Ok(()),
    }
}

/// The rig a qualification belongs to: `<plant kind>/<arm>/<sensor>`.
pub fn rig_name(plant: &PlantSpec) -> String {
    match plant.kind {
        PlantKind::Ideal => plant.kind.key().to_owned(),
        PlantKind::Rapier => format!(
            "{}/{}/{}",
            plant.kind.key(),
            plant.arm.key(),
            plant.sensor.key()
        ),
    }
}

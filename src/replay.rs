//! Replaying a scenario: build its plant, run each of its controllers to the end, rebuild and
//! judge the path, score it against the exact contour. The CLI, the suite, the regression
//! check and the tests all replay through here.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Instant;

use nalgebra::{Isometry3, Point3, Vector3};

use crate::controller::{
    BoxedController, CartesianCommand, FrictionCompensation, HardwareInterface, Measurement,
};
use crate::plant::{SpringWallPlant, ToolPathWall};
use crate::report::{self, ArmSetting, RigSetting, RunCost};
use crate::runner::{self, GroundTruth, RunRecord, TraceRow};
use crate::scenario::{PlantKind, ReportSpec, Scenario};
use crate::world::{DriveConfig, World, WorldError};

/// What a replay returns per controller; defined with the report that judges and scores it.
pub use crate::report::LawRun;

/// Where a replay's controllers come from: fresh ones, before their first update, for every
/// replay of a scenario. [`BuiltIn`] gives the scenario's own; a user's program passes its
/// own source (any `Fn(&Scenario) -> Result<Vec<BoxedController>, String>`) to the CLI.
pub trait ControllerSource: Sync {
    /// The controllers to run on `scenario`, in order, or why there can be none (one line,
    /// naming the scenario key or parameter to blame).
    fn controllers(&self, scenario: &Scenario) -> Result<Vec<BoxedController>, String>;

    /// Whether these are the scenario's own controllers, whose replays scenarios that
    /// simulate the same thing may share.
    fn is_built_in(&self) -> bool {
        false
    }

    /// Who makes these controllers, when the controller's own name and this program's `run`
    /// do not say it (a Python factory): a sweep's results and report name it, and replay a
    /// variant with it. `None`, the default: the controller's name says it, and this
    /// program's `run FILE` replays it.
    fn origin(&self) -> Option<ControllerOrigin> {
        None
    }
}

/// Who made a run's controller, beyond the name the controller gives itself.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ControllerOrigin {
    /// The name results print (for a Python factory, its qualified name and a digest of its
    /// parameters).
    pub name: String,
    /// The command that replays one variant with it, `{scenario}` standing for the variant's
    /// scenario file.
    pub replay: String,
}

/// The scenario's own controllers: `[controller] law`, then with `report.compare_laws` the
/// other step law.
#[derive(Debug, Clone, Copy, Default)]
pub struct BuiltIn;

impl ControllerSource for BuiltIn {
    fn controllers(&self, scenario: &Scenario) -> Result<Vec<BoxedController>, String> {
        Ok(scenario.controllers())
    }

    fn is_built_in(&self) -> bool {
        true
    }
}

impl<F> ControllerSource for F
where
    F: Fn(&Scenario) -> Result<Vec<BoxedController>, String> + Sync,
{
    fn controllers(&self, scenario: &Scenario) -> Result<Vec<BoxedController>, String> {
        self(scenario)
    }
}

/// Sees a replay as it runs (a live viewer, a progress bar). Every method does nothing by
/// default.
pub trait Observer {
    /// A controller's run starts: `law` is its name, `index` its place in the run's
    /// controllers.
    fn start_run(&mut self, _index: usize, _law: &str) {}
    /// One control period: the recorded row and every robot link's simulated pose in the
    /// robot base frame, m (none on the ideal plant).
    fn period(&mut self, _row: &TraceRow, _links_b: &[(&str, Isometry3<f64>)]) {}
}

/// An observer that sees nothing.
impl Observer for () {}

/// The plant's friction and stiffness, the believed stiffness and the scenario's own
/// controller's compensation, as the metrics report them.
pub fn rig_setting(scenario: &Scenario) -> RigSetting {
    RigSetting {
        mu: scenario.spec.plant.friction,
        compensation: scenario.controller.config().friction.compensation,
        stiffness_n_per_m: scenario.stiffness_n_per_m,
        believed_stiffness_n_per_m: scenario.believed_stiffness_n_per_m,
        stiffness_source: scenario.compensation.stiffness,
        arm: arm_setting(scenario),
    }
}

/// The real arm of `scenario` as the metrics state it, or `None` on the ideal arm.
fn arm_setting(scenario: &Scenario) -> Option<ArmSetting> {
    let drive = &scenario.drive;
    (*drive != DriveConfig::IDEAL).then(|| ArmSetting {
        preset: scenario.spec.drive.preset.map(|p| p.key()),
        command_delay_ms: drive.command_delay_s * 1e3,
        command_jitter_ms: drive.command_jitter_s * 1e3,
        sensor_delay_ms: drive.sensor_delay_s * 1e3,
        sensor_jitter_ms: drive.sensor_jitter_s * 1e3,
        joint_drives: drive.joints.is_some(),
    })
}

/// Runs the scenario's own controllers on a fresh plant of its kind each, in order.
pub fn replay(scenario: &Scenario, observer: &mut dyn Observer) -> Result<Vec<LawRun>, WorldError> {
    replay_with(scenario, scenario.controllers(), observer)
}

/// Runs `controllers` on `scenario`, each on a fresh plant of the scenario's kind, in order.
pub fn replay_with(
    scenario: &Scenario,
    controllers: Vec<BoxedController>,
    observer: &mut dyn Observer,
) -> Result<Vec<LawRun>, WorldError> {
    controllers
        .into_iter()
        .enumerate()
        .map(|(index, mut controller)| {
            let law = controller.name().to_owned();
            observer.start_run(index, &law);
            let compensation = controller.friction_compensation();
            let controller = controller.as_mut();
            let started = Instant::now();
            let mut plant = plant(scenario)?;
            let record = runner::run(
                controller,
                &mut plant,
                scenario.max_duration_s,
                |row, plant| observer.period(row, &plant.link_poses_b()),
            );
            let physics_steps = plant.physics_steps();
            let cost = RunCost {
                physics_steps,
                wall_time_s: started.elapsed().as_secs_f64(),
            };
            Ok(law_run(scenario, law, compensation, record, Some(cost)))
        })
        .collect()
}

/// The first controller `source` makes for `scenario`'s run on a plant of its own: what one
/// sweep variant is.
pub fn run_first(scenario: &Scenario, source: &dyn ControllerSource) -> Result<LawRun, String> {
    first_controller(scenario, source).and_then(|controller| alone(scenario, controller))
}

/// The first controller `source` makes for `scenario`.
pub fn first_controller(
    scenario: &Scenario,
    source: &dyn ControllerSource,
) -> Result<BoxedController, String> {
    source
        .controllers(scenario)?
        .into_iter()
        .next()
        .ok_or_else(|| "the controller source made no controller".to_owned())
}

/// `controller`'s run of `scenario` on a plant of its own.
pub fn alone(scenario: &Scenario, controller: BoxedController) -> Result<LawRun, String> {
    replay_with(scenario, vec![controller], &mut ())
        .map_err(|error| error.to_string())?
        .into_iter()
        .next()
        .ok_or_else(|| "the replay made no run".to_owned())
}

/// The plant of a scenario, of either kind, behind the one hardware interface.
pub enum ScenarioPlant {
    /// `[plant] kind = "ideal"`: the spring wall.
    Ideal(Box<SpringWallPlant<ToolPathWall>>),
    /// `[plant] kind = "rapier"`: the arm in the rapier world.
    Rapier(Box<World>),
}

impl ScenarioPlant {
    /// Every robot link's simulated pose in the robot base frame, m (none on the ideal
    /// plant).
    pub fn link_poses_b(&self) -> Vec<(&str, Isometry3<f64>)> {
        match self {
            Self::Ideal(_) => Vec::new(),
            Self::Rapier(world) => world.link_poses_b(),
        }
    }

    /// The physics steps taken so far (none on the ideal plant).
    pub fn physics_steps(&self) -> u64 {
        match self {
            Self::Ideal(_) => 0,
            Self::Rapier(world) => world.physics_steps(),
        }
    }
}

impl HardwareInterface for ScenarioPlant {
    type Error = WorldError;

    fn read(&mut self) -> Result<Measurement, WorldError> {
        match self {
            Self::Ideal(plant) => plant.read().map_err(|never| match never {}),
            Self::Rapier(world) => world.read(),
        }
    }

    fn write(&mut self, command: &CartesianCommand) -> Result<(), WorldError> {
        match self {
            Self::Ideal(plant) => plant.write(command).map_err(|never| match never {}),
            Self::Rapier(world) => world.write(command),
        }
    }
}

impl GroundTruth for ScenarioPlant {
    fn true_contact_force_t(&self) -> Vector3<f64> {
        match self {
            Self::Ideal(plant) => plant.true_contact_force_t(),
            Self::Rapier(world) => world.true_contact_force_t(),
        }
    }

    fn true_probe_centre_t(&self) -> Point3<f64> {
        match self {
            Self::Ideal(plant) => plant.true_probe_centre_t(),
            Self::Rapier(world) => world.true_probe_centre_t(),
        }
    }
}

/// The plant of `scenario`'s kind, at its start (the rapier world settled and tared).
pub fn plant(scenario: &Scenario) -> Result<ScenarioPlant, WorldError> {
    Ok(match scenario.spec.plant.kind {
        PlantKind::Ideal => ScenarioPlant::Ideal(Box::new(ideal_plant(scenario))),
        PlantKind::Rapier => ScenarioPlant::Rapier(Box::new(world(scenario)?)),
    })
}

/// The ideal plant of `scenario`, at its start.
pub fn ideal_plant(scenario: &Scenario) -> SpringWallPlant<ToolPathWall> {
    SpringWallPlant::new(
        ToolPathWall::new(&scenario.workpiece),
        scenario.stiffness_n_per_m,
        scenario.tool_radius_m,
        scenario.start_t,
    )
    .with_friction(scenario.spec.plant.friction)
    .with_latency(&scenario.drive, scenario.spec.seed)
    .with_tool_position(scenario.spec.plant.tool_position)
}

/// The rapier world of `scenario`, settled and tared at its start.
pub fn world(scenario: &Scenario) -> Result<World, WorldError> {
    World::new(
        scenario.world_config(),
        &scenario.workpiece,
        scenario.tool_start_t(),
    )
}

/// One controller's run of `scenario` from its record: the path rebuilt and judged, the
/// metrics against the exact contour, with the plant's friction and the controller's
/// `compensation`. `cost` is reported as given (`None` for a run scored from a trace).
pub fn law_run(
    scenario: &Scenario,
    law: String,
    compensation: FrictionCompensation,
    record: RunRecord,
    cost: Option<RunCost>,
) -> LawRun {
    let path = report::judge(&record, &scenario.filter, &scenario.compensation);
    let rig = RigSetting {
        compensation,
        ..rig_setting(scenario)
    };
    let metrics = report::compute(&record, &path, &scenario.workpiece, rig);
    LawRun {
        law,
        record,
        path,
        metrics,
        cost,
    }
}

/// A scenario's runs, or why they could not be made.
pub type SharedRuns = Result<Arc<Vec<LawRun>>, Arc<WorldError>>;

/// Replays shared by the scenarios that simulate the same thing, computed once: Fig. 9–13
/// window Fig. 8's run and differ from it only in what their report draws. Safe to use from
/// several threads: a second thread asking for a replay under way waits for it.
#[derive(Debug, Default)]
pub struct SharedReplays {
    runs: Mutex<HashMap<String, Arc<OnceLock<SharedRuns>>>>,
}

impl SharedReplays {
    /// The runs of `scenario`: replayed now, or the ones of an earlier scenario that
    /// simulates the same thing.
    pub fn replay(&self, scenario: &Scenario) -> SharedRuns {
        let cell = {
            let mut runs = self
                .runs
                .lock()
                .unwrap_or_else(|poisoned| poisoned.into_inner());
            runs.entry(simulation_key(scenario)).or_default().clone()
        };
        cell.get_or_init(|| replay(scenario, &mut ()).map(Arc::new).map_err(Arc::new))
            .clone()
    }
}

/// What decides a scenario's runs: all of it but its name, its description and the figures
/// its report draws (whether it compares laws does decide them), and the URDF it resolved.
fn simulation_key(scenario: &Scenario) -> String {
    let mut spec = scenario.spec.clone();
    spec.name.clear();
    spec.description.clear();
    spec.report = ReportSpec {
        compare_laws: spec.report.compare_laws,
        ..ReportSpec::default()
    };
    format!(
        "{}|{:?}",
        serde_json::to_string(&spec).unwrap_or_default(),
        scenario.urdf
    )
}

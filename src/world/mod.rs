//! The rapier world: the SCORBOT-ER VII from its URDF, servoed joint by joint; the tool on a
//! compliant sensor element at the wrist; the workpiece wall; and the simulated wrist
//! sensor. It implements the controller's [`HardwareInterface`], so the controller drives it
//! exactly as it would drive the real arm.
//!
//! Two plants carry the arm ([`ArmPlant`]): `chain` (the default) steps the arm's dynamics in
//! fixed-size code and keeps only the contact (probe, flexure, wall) in rapier; `multibody`,
//! the reference, puts the whole rig in one rapier world, the arm a rapier multibody. Both
//! load the same URDF, servo the same gains and feed the same sensor.
//!
//! One control period (`write`): the Cartesian command is ramped across the period; at every
//! physics step the ramped tool-centre target goes through the closed-form inverse kinematics
//! to joint targets (with their rate as velocity feed-forward), the joint servos track them,
//! rapier steps, and the sensor's signal chain samples the physical wrench. `read` reports
//! the encoder-based tool pose and the sensor reading, in the task frame.
//!
//! Where F = kX comes from: the tool is its own dynamic body, joined to the `ft_sensor` link
//! by a three-axis linear spring of stiffness k with locked rotations — a strain-gauge
//! flexure. The sensor measures k times its deflection, in the sensor frame. The contact
//! itself is made stiff (2400 Hz contact softness), so the flexure is the softest element
//! in the loop.

mod batch;
mod chain_arm;
mod contact;
mod convert;
mod delay;
mod drive;
mod fuse;
mod joint_drive;
mod joint_response;
mod multibody_arm;
mod physics;
mod rig;
mod servo;

use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::controller::{CartesianCommand, HardwareInterface, Measurement, Wrench};
use crate::robot::{ArmModel, IkError, UrdfError, UrdfSource};
use crate::sensor::SensorConfig;
use crate::workpiece::{Workpiece, WorkpieceError};
pub use batch::{BatchError, WorldBatch};
pub use contact::CollisionSlot;
use contact::Probe;
pub use delay::{CommandDelay, SensorDelay};
pub use drive::{DriveConfig, JointDrives, ServoTuning};
pub use fuse::fuse_fixed_child;
pub use joint_drive::FollowingError;
pub use joint_response::{JointResponse, joint_response};
pub use physics::{Physics, UrdfMultibody, flexure_joint, flexure_springs, rig_parameters};
pub use rig::Rig;

/// Which plant carries the arm's dynamics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ArmPlant {
    /// The arm as a five-joint chain in fixed-size arithmetic (mass matrix, Newton–Euler
    /// bias, servos solved implicitly in one 5×5 Cholesky), the contact in a small rapier
    /// world whose sensor body follows the flange.
    #[default]
    Chain,
    /// The reference: the arm as a rapier multibody, its servos rapier's motors, the
    /// flexure and the contact in the same rapier world.
    Multibody,
}

impl ArmPlant {
    /// rapier's constraint-solver iterations per substep when the scenario gives none. The
    /// multibody needs [`WorldConfig::DEFAULT_SOLVER_ITERATIONS`] for its flexure's locked
    /// rotations; the chain's contact world holds one body, and four iterations give its
    /// twenty's figures (fig07, fig08 and both friction runs against the reference: force
    /// RMS, path RMS and max, loop time all alike within the runs' own scatter) at 80 % of
    /// the cost (fig08: 7.0 against 8.8 µs a step).
    pub fn default_solver_iterations(self) -> usize {
        match self {
            Self::Chain => 4,
            Self::Multibody => WorldConfig::DEFAULT_SOLVER_ITERATIONS,
        }
    }

    /// The value of `plant.arm` that selects it.
    pub fn key(self) -> &'static str {
        match self {
            Self::Chain => "chain",
            Self::Multibody => "multibody",
        }
    }
}

/// What the measured tool-centre position is: where the arm's encoders put it, or the probe's
/// own centre.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ToolPosition {
    /// The tool centre the arm's encoders give (forward kinematics of the joint angles; the
    /// ideal plant's commanded mount): the flexure's deflection F/k lies between it and the
    /// probe, and radius compensation takes it out.
    #[default]
    Encoders,
    /// The probe's centre itself, measured directly (a tracker on the tool, a simulator that
    /// reports the probe's pose): no compliance lies between it and the contact.
    Probe,
}

impl ToolPosition {
    /// The value of `plant.tool_position` that selects it.
    pub fn key(self) -> &'static str {
        match self {
            Self::Encoders => "encoders",
            Self::Probe => "probe",
        }
    }
}

/// A simulated arm carrying the tool on its flexure against the wall: what a [`Rig`] steps.
/// Its bodies live in a rapier world it is given, with the probe and the wall, so what
/// concerns only them is provided here.
trait SimulatedArm {
    /// The probe in the world.
    fn probe(&self) -> &Probe;
    /// The same, to change.
    fn probe_mut(&mut self) -> &mut Probe;
    /// Every rapier body it put in the world.
    fn bodies(&self) -> Vec<rapier3d::prelude::RigidBodyHandle>;
    /// The pose of every URDF link frame as simulated, base frame, by link name.
    fn link_poses_b(&self, physics: &Physics) -> Vec<(&str, Isometry3<f64>)>;
    /// The joint angles (ideal encoders), rad.
    fn joint_angles(&self, physics: &Physics) -> [f64; 5];
    /// Sets each servo's target angle (rad) and rate (rad/s) for the next step of `dt` (s).
    fn set_targets(&mut self, physics: &mut Physics, q: &[f64; 5], rate: &[f64; 5], dt: f64);
    /// What the arm does before rapier steps `dt` (s): whatever it moves outside rapier.
    fn before_step(&mut self, physics: &mut Physics, dt: f64);
    /// What the arm takes from rapier's step once it is made.
    fn after_step(&mut self, physics: &Physics);
    /// The wrench the tool applies to the sensor through the flexure, sensor frame, about its
    /// origin.
    fn flexure_wrench_s(&self, physics: &Physics) -> Wrench;
    /// Whether the state is finite.
    fn is_finite(&self, physics: &Physics) -> bool;

    /// The motors' angles as simulated, rad: what exact encoders on them would read (the
    /// encoders' own angles on the ideal arm).
    fn motor_angles(&self, physics: &Physics) -> [f64; 5] {
        self.joint_angles(physics)
    }

    /// The links' angles as simulated, rad: beyond any backlash and give (the encoders' own
    /// angles on the ideal arm).
    fn link_angles(&self, physics: &Physics) -> [f64; 5] {
        self.joint_angles(physics)
    }

    /// The first following error that tripped the joint drives, if any has (never on the
    /// ideal arm's servos).
    fn following_error(&self) -> Option<FollowingError> {
        None
    }

    /// Adds the workpiece wall, `shape` in the workpiece frame, at `base_from_task` with
    /// Coulomb friction `friction`.
    fn add_wall(
        &mut self,
        physics: &mut Physics,
        shape: rapier3d::prelude::SharedShape,
        base_from_task: Isometry3<f64>,
        friction: f64,
    ) {
        self.probe_mut()
            .add_wall(physics, shape, base_from_task, friction);
    }

    /// The probe's centre as simulated, base frame, m.
    fn probe_centre_b(&self, physics: &Physics) -> Point3<f64> {
        self.probe().centre_b(physics)
    }

    /// The contact force the wall exerted on the tool over the last step of `dt` (s), base
    /// frame, N.
    fn contact_force_b(&self, physics: &Physics, dt: f64) -> Vector3<f64> {
        self.probe().contact_force_b(physics, dt)
    }
}

/// The tool centre in the sensor frame, m.
fn sensor_to_tool_centre(model: &ArmModel) -> Vector3<f64> {
    (model.flange_to_sensor().inverse() * model.flange_to_tool_centre())
        .translation
        .vector
}

/// Everything that sets up the world, SI units.
#[derive(Debug, Clone)]
pub struct WorldConfig {
    /// The arm's URDF.
    pub urdf: UrdfSource,
    /// The plant that carries the arm's dynamics. Default [`ArmPlant::Chain`].
    pub arm: ArmPlant,
    /// Radius of the probe sphere, m: the URDF's `tool` collision sphere is resized to it, so
    /// the world simulates the tool the scenario describes.
    pub tool_radius_m: f64,
    /// Coulomb friction coefficient between the probe and the wall. Default 0.
    pub friction: f64,
    /// Longest physics step, s: each command's duration is split into the fewest equal
    /// steps no longer than this. Default 1 ms.
    pub physics_step_s: f64,
    /// Solver substeps per physics step (rapier's `num_solver_iterations`), 1 to
    /// [`Self::MAX_SOLVER_ITERATIONS`]. Each substep rebuilds the multibody's mass matrix,
    /// the dearest part of a step.
    pub solver_substeps: usize,
    /// Constraint-solver iterations per substep (rapier's `num_internal_pgs_iterations`), 1
    /// to [`Self::MAX_SOLVER_ITERATIONS`]. They converge the joints, the flexure and the
    /// contact without rebuilding the mass matrix.
    pub solver_iterations: usize,
    /// Stiffness of the sensor flexure (per axis), N/m. Default 5 kN/m.
    pub flexure_stiffness_n_per_m: f64,
    /// Damping ratio of the flexure with the tool's mass. Default 0.7.
    pub flexure_damping_ratio: f64,
    /// The sensor's signal chain.
    pub sensor: SensorConfig,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Time the arm holds still at the start before the tare, s. Default 0.3 s.
    pub settle_s: f64,
    /// Whether the sensor is tared once the settling ends (otherwise its readings keep the
    /// bias and the tool's weight).
    pub tare: bool,
    /// The interface's latency and the joint drives. Default [`DriveConfig::IDEAL`].
    pub drive: DriveConfig,
    /// What a read reports as the tool centre. Default [`ToolPosition::Encoders`].
    pub tool_position: ToolPosition,
}

impl WorldConfig {
    /// The default solver substeps per physics step: one. On `fig08_path`, one substep of
    /// ten iterations tracks as well as four substeps of one iteration (force RMS 0.0632
    /// against 0.0636 N, path RMS 0.0085 against 0.0087 mm) at 45 % of the cost.
    pub const DEFAULT_SOLVER_SUBSTEPS: usize = 1;
    /// The default constraint-solver iterations per substep: twenty. The flexure's locked
    /// rotations converge with them: at ten the probe tilted unmeasured by 4 µm under the
    /// contact's torque (fig08 with the ideal sensor: path RMS 0.0034 mm), at twenty by
    /// under 1 µm (0.0013 mm), at forty 0.0010 mm for twice the solver work.
    pub const DEFAULT_SOLVER_ITERATIONS: usize = 20;
    /// The most substeps, or iterations per substep, a scenario may ask for.
    pub const MAX_SOLVER_ITERATIONS: usize = 64;
}

/// What can go wrong in the world.
#[derive(Debug, Error)]
pub enum WorldError {
    /// The URDF could not be used.
    #[error(transparent)]
    Urdf(#[from] UrdfError),
    /// The URDF could not be loaded into rapier.
    #[error("{file}: rapier cannot load it: {message}")]
    RapierUrdf {
        /// The URDF, as [`UrdfSource::name`] names it.
        file: String,
        /// rapier3d-urdf's message.
        message: String,
    },
    /// The workpiece could not be built.
    #[error("workpiece: {0}")]
    Workpiece(#[from] WorkpieceError),
    /// A tool-centre target the arm cannot reach.
    #[error("t = {time_s:.3} s: target out of reach: {error}")]
    Unreachable {
        /// Simulated time, s.
        time_s: f64,
        /// Why.
        error: IkError,
    },
    /// A point of the workpiece's ideal tool path the arm cannot reach with the tool down.
    #[error("the tool path leaves the arm's reach at ({:.1}, {:.1}) mm (workpiece frame): {error}", point_t.x * 1e3, point_t.y * 1e3)]
    PathOutOfReach {
        /// The first unreachable point, workpiece frame, m.
        point_t: Point3<f64>,
        /// Why.
        error: IkError,
    },
    /// The physics produced NaN or infinity.
    #[error("t = {time_s:.3} s: the physics state is not finite")]
    NonFinite {
        /// Simulated time, s.
        time_s: f64,
    },
    /// A rig was read, or given a command, while its last motion was still under way: whoever
    /// holds its world has not stepped it to the end.
    #[error("t = {time_s:.3} s: the last command's motion has not been stepped to its end")]
    MotionUnderWay {
        /// Simulated time, s.
        time_s: f64,
    },
    /// A joint lagged its command by more than its drive's trip angle: the drives stop the
    /// arm, as a real controller does.
    #[error("t = {time_s:.3} s: following error on joint {} ({}): the encoder lags the command by {:.4}°, past the drive's trip at {:.4}°; the drives stopped the arm", error.joint + 1, crate::robot::JOINT_NAMES[error.joint], error.lag_rad.abs().to_degrees(), error.trip_rad.to_degrees())]
    FollowingError {
        /// Simulated time, s.
        time_s: f64,
        /// Which joint, by how much.
        error: FollowingError,
    },
    /// Joint drives asked of the multibody reference, which models the ideal arm's only.
    #[error(
        "the joint drives (backlash, give, servo tuning, encoder counts, limits) need plant.arm = \"chain\"; the multibody reference models the ideal arm's servos only"
    )]
    DrivesNeedChain,
    /// A sensor parameter is invalid.
    #[error("sensor: {0}")]
    Sensor(#[from] crate::sensor::SensorConfigError),
}

/// The simulated rig alone in a rapier world of its own: arm, tool, sensor and workpiece. Its
/// [`HardwareInterface::write`] runs the command's motion before it returns.
pub struct World {
    rig: Rig,
    physics: Physics,
}

impl World {
    /// Builds the world with the tool centre at `start_t` (task frame, m) and lets it settle,
    /// then tares the sensor as an operator would.
    pub fn new(
        config: WorldConfig,
        workpiece: &Workpiece,
        start_t: Point3<f64>,
    ) -> Result<Self, WorldError> {
        let mut physics = Physics::empty(Rig::parameters(&config)?);
        let rig = Rig::build(
            config,
            workpiece,
            start_t,
            &mut physics,
            CollisionSlot::FIRST,
        )?;
        let mut world = Self { rig, physics };
        world.run_motion()?;
        Ok(world)
    }

    /// Steps the rig's motion under way to its end.
    fn run_motion(&mut self) -> Result<(), WorldError> {
        while let Some((_, dt)) = self.rig.steps_left() {
            if self.rig.before_step(&mut self.physics) {
                self.physics.parameters.dt = dt as rapier3d::prelude::Real;
                self.physics.step();
                self.rig.after_step(&self.physics);
            }
        }
        self.rig.take_outcome().unwrap_or(Ok(()))
    }

    /// The sensor's reading before tare (what its ADC holds), sensor frame, about its origin.
    pub fn raw_wrench_s(&self) -> Wrench {
        self.rig.raw_wrench_s()
    }

    /// The pose of every URDF link frame as simulated, base frame (m), by link name: what a
    /// viewer draws.
    pub fn link_poses_b(&self) -> Vec<(&str, Isometry3<f64>)> {
        self.rig.link_poses_b(&self.physics)
    }

    /// The workpiece frame in the robot base frame.
    pub fn base_from_task(&self) -> Isometry3<f64> {
        self.rig.base_from_task()
    }

    /// The joint angles as simulated, rad, base to wrist roll: what the encoders read.
    pub fn joint_angles(&self) -> [f64; 5] {
        self.rig.joint_angles()
    }

    /// The motors' angles, rad: [`Rig::motor_angles`].
    pub fn motor_angles(&self) -> [f64; 5] {
        self.rig.motor_angles()
    }

    /// The links' angles, rad: [`Rig::link_angles`].
    pub fn link_angles(&self) -> [f64; 5] {
        self.rig.link_angles()
    }

    /// How far the joint servos left the tool centre from where they were commanded over the
    /// last control period, task frame, m: [`Rig::servo_tracking_error_t`].
    pub fn servo_tracking_error_t(&self) -> Vector3<f64> {
        self.rig.servo_tracking_error_t()
    }

    /// Physics steps taken since the run started.
    pub fn physics_steps(&self) -> u64 {
        self.rig.physics_steps()
    }

    /// The true force the wall exerts on the tool (from the solver's contact impulses),
    /// task frame, N — the ground truth the sensor reading is compared with.
    pub fn contact_force_t(&self) -> Vector3<f64> {
        self.rig.contact_force_t()
    }

    /// Where the probe's centre really is (the tool body as simulated, flexure deflection and
    /// all), task frame, m — the ground truth behind the encoder-based tool centre.
    pub fn probe_centre_t(&self) -> Point3<f64> {
        self.rig.probe_centre_t()
    }
}

impl crate::runner::GroundTruth for World {
    fn true_contact_force_t(&self) -> Vector3<f64> {
        self.contact_force_t()
    }

    fn true_probe_centre_t(&self) -> Point3<f64> {
        self.probe_centre_t()
    }
}

impl HardwareInterface for World {
    type Error = WorldError;

    fn read(&mut self) -> Result<Measurement, WorldError> {
        self.rig.read()
    }

    fn write(&mut self, command: &CartesianCommand) -> Result<(), WorldError> {
        self.rig.write(command)?;
        self.run_motion()
    }
}

/// How a command of `duration_s` is stepped: the fewest equal steps no longer than
/// `max_step_s` (to within 1e-9 of a step), and their length. A duration that is a whole
/// number of `max_step_s` steps is stepped with `max_step_s` itself.
fn physics_steps(duration_s: f64, max_step_s: f64) -> (usize, f64) {
    let steps = (duration_s / max_step_s - 1e-9).ceil().max(1.0);
    let whole = (steps * max_step_s - duration_s).abs() <= 1e-9 * max_step_s;
    (
        steps as usize,
        if whole {
            max_step_s
        } else {
            duration_s / steps
        },
    )
}

/// Spacing of the tool-path points [`check_reach`] tries, m.
const REACH_CHECK_STEP_M: f64 = 1e-3;

/// Fails with the first point of the workpiece's ideal tool path, at tool-centre height
/// `height_m`, that the arm cannot reach with the tool down: a part out of reach is an error
/// before the run, not a stop half-way round.
fn check_reach(
    model: &ArmModel,
    workpiece: &Workpiece,
    base_from_task: Isometry3<f64>,
    height_m: f64,
) -> Result<(), WorldError> {
    let path = workpiece.tool_path();
    let count = (path.perimeter() / REACH_CHECK_STEP_M).ceil() as usize;
    for i in 0..count {
        let p = path.point_at(i as f64 * REACH_CHECK_STEP_M).position;
        let point_t = Point3::new(p.x, p.y, height_m);
        model
            .ik_tool_down(base_from_task * point_t, 0.0, crate::robot::Elbow::Up)
            .map_err(|error| WorldError::PathOutOfReach { point_t, error })?;
    }
    Ok(())
}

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

mod chain_arm;
mod contact;
mod convert;
mod fuse;
mod multibody_arm;
mod physics;
mod servo;

use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::clock::SimClock;
use crate::controller::{CartesianCommand, HardwareInterface, Measurement, Wrench};
use crate::robot::{ArmModel, IkError, UrdfError, UrdfSource};
use crate::sensor::{SensorConfig, WrenchSensor};
use crate::workpiece::{Workpiece, WorkpieceError};
use chain_arm::ChainArm;
use contact::Probe;
pub use fuse::fuse_fixed_child;
use multibody_arm::MultibodyArm;
pub use physics::{Physics, UrdfMultibody, flexure_joint, flexure_springs, rig_parameters};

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

/// A simulated arm carrying the tool on its flexure against the wall: what [`World`] steps.
/// The probe and the wall live in the plant's rapier world either way, so what concerns
/// only them is provided here.
trait SimulatedArm {
    /// The rapier world that holds the probe and the wall, and the probe in it.
    fn contact(&self) -> (&Physics, &Probe);
    /// The same, to change.
    fn contact_mut(&mut self) -> (&mut Physics, &mut Probe);
    /// The pose of every URDF link frame as simulated, base frame, by link name.
    fn link_poses_b(&self) -> Vec<(&str, Isometry3<f64>)>;
    /// The joint angles (ideal encoders), rad.
    fn joint_angles(&self) -> [f64; 5];
    /// Sets each servo's target angle (rad) and rate (rad/s) for the next step of `dt` (s).
    fn set_targets(&mut self, q: &[f64; 5], rate: &[f64; 5], dt: f64);
    /// One physics step of `dt` (s).
    fn step(&mut self, dt: f64);
    /// The wrench the tool applies to the sensor through the flexure, sensor frame, about its
    /// origin.
    fn flexure_wrench_s(&self) -> Wrench;
    /// Whether the state is finite.
    fn is_finite(&self) -> bool;

    /// Adds the workpiece wall at `base_from_task` with Coulomb friction `friction`.
    fn add_workpiece(
        &mut self,
        workpiece: &Workpiece,
        base_from_task: Isometry3<f64>,
        friction: f64,
    ) -> Result<(), WorldError> {
        let (physics, probe) = self.contact_mut();
        probe.add_wall(physics, workpiece, base_from_task, friction)
    }

    /// The probe's centre as simulated, base frame, m.
    fn probe_centre_b(&self) -> Point3<f64> {
        let (physics, probe) = self.contact();
        probe.centre_b(physics)
    }

    /// The contact force the wall exerted on the tool over the last step of `dt` (s), base
    /// frame, N.
    fn contact_force_b(&self, dt: f64) -> Vector3<f64> {
        let (physics, probe) = self.contact();
        probe.contact_force_b(physics, dt)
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
    /// A sensor parameter is invalid.
    #[error("sensor: {0}")]
    Sensor(#[from] crate::sensor::SensorConfigError),
}

/// The simulated rig: arm, tool, sensor and workpiece.
pub struct World {
    config: WorldConfig,
    model: ArmModel,
    arm: Box<dyn SimulatedArm + Send>,
    sensor: WrenchSensor,
    base_from_task: Isometry3<f64>,
    /// Commanded tool-centre position, base frame, m.
    target_b: Point3<f64>,
    /// Time since the run started (after settling and tare).
    clock: SimClock,
    /// Length of the last physics step, s.
    last_step_s: f64,
    physics_steps: u64,
    /// The encoders minus the commanded joint angles, averaged over the last command's
    /// physics steps, rad.
    servo_error_q: [f64; 5],
}

impl World {
    /// Builds the world with the tool centre at `start_t` (task frame, m) and lets it settle,
    /// then tares the sensor as an operator would.
    pub fn new(
        config: WorldConfig,
        workpiece: &Workpiece,
        start_t: Point3<f64>,
    ) -> Result<Self, WorldError> {
        config.sensor.validate()?;
        let model = config.urdf.model()?;
        let base_from_task = workpiece.base_from_workpiece();
        check_reach(&model, workpiece, base_from_task, start_t.z)?;
        let target_b = base_from_task * start_t;
        let q0 = model
            .ik_tool_down(target_b, 0.0, crate::robot::Elbow::Up)
            .map_err(|error| WorldError::Unreachable { time_s: 0.0, error })?;
        let mut arm: Box<dyn SimulatedArm + Send> = match config.arm {
            ArmPlant::Chain => Box::new(ChainArm::build(&config, &model, &q0)?),
            ArmPlant::Multibody => Box::new(MultibodyArm::build(&config, &model, &q0)?),
        };
        arm.add_workpiece(workpiece, base_from_task, config.friction)?;
        let sensor = WrenchSensor::new(config.sensor, config.seed)?;
        let mut world = Self {
            config,
            model,
            arm,
            sensor,
            base_from_task,
            target_b,
            clock: SimClock::new(),
            last_step_s: 0.0,
            physics_steps: 0,
            servo_error_q: [0.0; 5],
        };
        world.settle_and_tare(&q0)?;
        Ok(world)
    }

    /// The sensor's reading before tare (what its ADC holds), sensor frame, about its origin.
    pub fn raw_wrench_s(&self) -> Wrench {
        self.sensor.raw_reading()
    }

    /// The pose of every URDF link frame as simulated, base frame (m), by link name: what a
    /// viewer draws.
    pub fn link_poses_b(&self) -> Vec<(&str, Isometry3<f64>)> {
        self.arm.link_poses_b()
    }

    /// The workpiece frame in the robot base frame.
    pub fn base_from_task(&self) -> Isometry3<f64> {
        self.base_from_task
    }

    /// The joint angles as simulated, rad, base to wrist roll: what the encoders read.
    pub fn joint_angles(&self) -> [f64; 5] {
        self.arm.joint_angles()
    }

    /// How far the joint servos left the tool centre from where they were commanded over the
    /// last control period: the encoders' tool centre minus the commanded one, averaged over
    /// the period's physics steps (a box filter before the period's sampling), task frame,
    /// m. Mapped from the mean joint-angle error through the tool-centre Jacobian, which is
    /// exact to first order in errors of micro-radians.
    pub fn servo_tracking_error_t(&self) -> Vector3<f64> {
        let q = self.arm.joint_angles();
        let error_b =
            self.model.tool_centre_jacobian(&q) * nalgebra::Vector5::from(self.servo_error_q);
        self.base_from_task.inverse_transform_vector(&error_b)
    }

    /// Physics steps taken since the run started.
    pub fn physics_steps(&self) -> u64 {
        self.physics_steps
    }

    /// The true force the wall exerts on the tool (from the solver's contact impulses),
    /// task frame, N — the ground truth the sensor reading is compared with.
    pub fn contact_force_t(&self) -> Vector3<f64> {
        self.base_from_task
            .inverse_transform_vector(&self.arm.contact_force_b(self.last_step_s))
    }

    /// Where the probe's centre really is (the tool body as simulated, flexure deflection and
    /// all), task frame, m — the ground truth behind the encoder-based tool centre.
    pub fn probe_centre_t(&self) -> Point3<f64> {
        self.base_from_task
            .inverse_transform_point(&self.arm.probe_centre_b())
    }

    fn settle_and_tare(&mut self, q0: &[f64; 5]) -> Result<(), WorldError> {
        let dt = self.config.physics_step_s;
        let steps = (self.config.settle_s / dt).round().max(1.0) as usize;
        let mut sum = Wrench::default();
        let averaged = steps / 3 + 1;
        for i in 0..steps {
            self.arm.set_targets(q0, &[0.0; 5], dt);
            self.arm.step(dt);
            self.last_step_s = dt;
            let t = (i + 1) as f64 * dt;
            self.sensor.step(t, dt, &self.arm.flexure_wrench_s());
            if i + averaged >= steps {
                let raw = self.sensor.raw_reading();
                sum.force += raw.force;
                sum.torque += raw.torque;
            }
            if !self.arm.is_finite() {
                return Err(WorldError::NonFinite { time_s: t });
            }
        }
        let n = averaged as f64;
        self.sensor.tare(&Wrench {
            force: sum.force / n,
            torque: sum.torque / n,
        });
        Ok(())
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
        let q = self.arm.joint_angles();
        let pose = self.model.fk(&q);
        let task_from_base = self.base_from_task.inverse();
        Ok(Measurement {
            time_s: self.clock.now_s(),
            tool_centre_t: task_from_base * Point3::from(pose.tool_centre.translation.vector),
            pose_t_s: task_from_base * pose.sensor,
            wrench_s: self.sensor.reading(),
        })
    }

    fn write(&mut self, command: &CartesianCommand) -> Result<(), WorldError> {
        let (steps, dt) = physics_steps(command.duration_s, self.config.physics_step_s);
        let start = self.target_b;
        let delta_b = self
            .base_from_task
            .transform_vector(&command.displacement_t);
        let mut previous = self.ik(start)?;
        let mut error_sum = [0.0; 5];
        for i in 1..=steps {
            let target = start + delta_b * (i as f64 / steps as f64);
            let q = self.ik(target)?;
            let rate: [f64; 5] = std::array::from_fn(|j| (q[j] - previous[j]) / dt);
            self.arm.set_targets(&q, &rate, dt);
            self.arm.step(dt);
            self.last_step_s = dt;
            self.clock.advance(1, dt);
            self.physics_steps += 1;
            // The sensor's clock started at power-up, before the settling.
            let sensor_time = self.config.settle_s + self.clock.now_s();
            self.sensor
                .step(sensor_time, dt, &self.arm.flexure_wrench_s());
            if !self.arm.is_finite() {
                return Err(WorldError::NonFinite {
                    time_s: self.clock.now_s(),
                });
            }
            let measured = self.arm.joint_angles();
            for j in 0..5 {
                error_sum[j] += measured[j] - q[j];
            }
            previous = q;
        }
        self.servo_error_q = error_sum.map(|sum| sum / steps as f64);
        self.target_b = start + delta_b;
        Ok(())
    }
}

impl World {
    fn ik(&self, target_b: Point3<f64>) -> Result<[f64; 5], WorldError> {
        self.model
            .ik_tool_down(target_b, 0.0, crate::robot::Elbow::Up)
            .map_err(|error| WorldError::Unreachable {
                time_s: self.clock.now_s(),
                error,
            })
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

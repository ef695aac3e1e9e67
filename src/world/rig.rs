//! The rig without its rapier world: the arm's own state, the sensor, the clock, and the
//! motion under way, stepped one physics step at a time by whoever holds the world. A
//! [`World`](super::World) holds one rig and steps its motions at once; a
//! [`WorldBatch`](super::WorldBatch) holds the world of several and steps them in lockstep.
//!
//! A rig is hardware as a real arm is: [`HardwareInterface::write`] hands it a command and
//! returns, the motion runs while the world steps, and [`HardwareInterface::read`] reads the
//! encoders and the sensor once the motion is over. Everything a read needs is kept with the
//! rig (the encoders and the sensor at every step, the ground truth at the end of each
//! motion), so it reads without the world.

use nalgebra::{Isometry3, Point3, Vector3, Vector5};
use rapier3d::prelude::{ColliderHandle, RigidBodyHandle};

use super::contact::CollisionSlot;
use super::delay::{CommandDelay, SensorDelay};
use super::{
    ArmPlant, Physics, SimulatedArm, ToolPosition, WorldConfig, WorldError, physics_steps,
};
use crate::clock::SimClock;
use crate::controller::{CartesianCommand, HardwareInterface, Measurement, Wrench};
use crate::robot::{ArmModel, Elbow};
use crate::runner::GroundTruth;
use crate::sensor::WrenchSensor;
use crate::workpiece::Workpiece;

use super::chain_arm::ChainArm;
use super::multibody_arm::MultibodyArm;

/// The simulated rig of one scenario: arm, tool, sensor and workpiece, its bodies in a rapier
/// world it does not own.
pub struct Rig {
    config: WorldConfig,
    model: ArmModel,
    arm: Box<dyn SimulatedArm + Send>,
    sensor: WrenchSensor,
    base_from_task: Isometry3<f64>,
    slot: CollisionSlot,
    /// Commanded tool-centre position, base frame, m: where the commands written so far
    /// take it.
    target_b: Point3<f64>,
    /// The tool-centre target at the start, base frame, m: where a delayed command's
    /// displacement counts from.
    start_b: Point3<f64>,
    /// The commands on their way to the servos, when they are delayed.
    command_delay: Option<CommandDelay>,
    /// The sensor readings kept for a read to hand over an old one, when it is delayed.
    sensor_delay: Option<SensorDelay>,
    /// Time since the run started (after settling and tare).
    clock: SimClock,
    /// Length of the last physics step, s.
    last_step_s: f64,
    physics_steps: u64,
    /// The encoders at the end of the last step, rad.
    encoders: [f64; 5],
    /// The motors' and the links' angles at the end of the last step, rad (the encoders'
    /// exact angles, and beyond backlash and give).
    motor_angles: [f64; 5],
    link_angles: [f64; 5],
    /// The encoders minus the commanded joint angles, averaged over the last command's
    /// physics steps, rad.
    servo_error_q: [f64; 5],
    /// The motion under way, if any.
    motion: Option<Motion>,
    /// How the last motion ended, until a read or a [`Self::take_outcome`] takes it.
    outcome: Option<Result<(), WorldError>>,
    /// The ground truth at the end of the last motion.
    truth: Truth,
}

/// A motion's physics steps: `count` of `dt` seconds, `done` of them taken.
#[derive(Debug, Clone, Copy)]
struct Steps {
    count: usize,
    done: usize,
    dt: f64,
}

/// What the rig does over the physics steps it is given.
enum Motion {
    /// Holding still at `q0` before the tare, averaging the raw reading over the last
    /// `averaged` steps.
    Settle {
        steps: Steps,
        q0: [f64; 5],
        averaged: usize,
        sum: Wrench,
    },
    /// A command's ramp from `start_b` by `delta_b` (base frame, m); `previous` the joint
    /// targets of the step before, `target` this step's.
    Command {
        steps: Steps,
        start_b: Point3<f64>,
        delta_b: Vector3<f64>,
        previous: [f64; 5],
        target: [f64; 5],
        error_sum: [f64; 5],
    },
}

impl Motion {
    fn steps(&self) -> Steps {
        match self {
            Self::Settle { steps, .. } | Self::Command { steps, .. } => *steps,
        }
    }
}

/// The rapier handles of what a rig put in its world.
#[derive(Debug, Clone)]
pub(crate) struct RigHandles {
    /// Every body (their colliders and joints hang on them).
    pub(crate) bodies: Vec<RigidBodyHandle>,
    /// The probe sphere's collider.
    pub(crate) probe: ColliderHandle,
    /// The wall's collider, fixed, on no body.
    pub(crate) wall: Option<ColliderHandle>,
}

/// The ground truth as the last motion left it, task frame.
#[derive(Debug, Clone, Copy)]
struct Truth {
    contact_force_t: Vector3<f64>,
    probe_centre_t: Point3<f64>,
}

impl Rig {
    /// The rapier world's integration parameters a rig of `config` needs: a world holds rigs
    /// whose parameters are equal.
    pub fn parameters(
        config: &WorldConfig,
    ) -> Result<rapier3d::prelude::IntegrationParameters, WorldError> {
        match config.arm {
            ArmPlant::Chain => ChainArm::parameters(config),
            ArmPlant::Multibody => Ok(MultibodyArm::parameters(config)),
        }
    }

    /// Builds the rig into `physics` (made with [`Self::parameters`]) in collision slot
    /// `slot`, the tool centre at `start_t` (task frame, m), and starts its settling: held
    /// still for `settle_s`, then tared as an operator would, once its steps are taken.
    pub fn build(
        config: WorldConfig,
        workpiece: &Workpiece,
        start_t: Point3<f64>,
        physics: &mut Physics,
        slot: CollisionSlot,
    ) -> Result<Self, WorldError> {
        config.sensor.validate()?;
        if config.drive.joints.is_some() && config.arm == ArmPlant::Multibody {
            return Err(WorldError::DrivesNeedChain);
        }
        let model = config.urdf.model()?;
        let base_from_task = workpiece.base_from_workpiece();
        super::check_reach(&model, workpiece, base_from_task, start_t.z)?;
        let target_b = base_from_task * start_t;
        let q0 = model
            .ik_tool_down(target_b, 0.0, Elbow::Up)
            .map_err(|error| WorldError::Unreachable { time_s: 0.0, error })?;
        // What can fail comes first, so that a rig that cannot be built leaves nothing in a
        // world it shares.
        let wall = workpiece.wall_collider_shape()?;
        let sensor = WrenchSensor::new(config.sensor, config.seed)?;
        let mut arm: Box<dyn SimulatedArm + Send> = match config.arm {
            ArmPlant::Chain => Box::new(ChainArm::build(&config, &model, &q0, physics, slot)?),
            ArmPlant::Multibody => {
                Box::new(MultibodyArm::build(&config, &model, &q0, physics, slot)?)
            }
        };
        arm.add_wall(physics, wall, base_from_task, config.friction);
        let dt = config.physics_step_s;
        let count = (config.settle_s / dt).round().max(1.0) as usize;
        let encoders = arm.joint_angles(physics);
        let (motor_angles, link_angles) = (arm.motor_angles(physics), arm.link_angles(physics));
        let (drive, seed) = (config.drive, config.seed);
        let rig = Self {
            config,
            model,
            arm,
            sensor,
            base_from_task,
            slot,
            target_b,
            start_b: target_b,
            command_delay: drive
                .delays_commands()
                .then(|| CommandDelay::new(drive.command_delay_s, drive.command_jitter_s, seed)),
            sensor_delay: drive
                .delays_sensor()
                .then(|| SensorDelay::new(drive.sensor_delay_s, drive.sensor_jitter_s, seed)),
            clock: SimClock::new(),
            last_step_s: 0.0,
            physics_steps: 0,
            encoders,
            motor_angles,
            link_angles,
            servo_error_q: [0.0; 5],
            motion: Some(Motion::Settle {
                steps: Steps { count, done: 0, dt },
                q0,
                averaged: count / 3 + 1,
                sum: Wrench::default(),
            }),
            outcome: None,
            // Taken at the end of the settling, before anyone reads.
            truth: Truth {
                contact_force_t: Vector3::zeros(),
                probe_centre_t: Point3::origin(),
            },
        };
        Ok(rig)
    }

    /// The steps left of the motion under way and their length (s), if one is.
    pub fn steps_left(&self) -> Option<(usize, f64)> {
        self.motion.as_ref().map(|motion| {
            let steps = motion.steps();
            (steps.count - steps.done, steps.dt)
        })
    }

    /// The collision slot its probe and wall carry.
    pub fn slot(&self) -> CollisionSlot {
        self.slot
    }

    /// Readies the next step of the motion under way: the servo targets, and whatever the arm
    /// moves outside rapier's step. `false` when there is no step to take: no motion, or the
    /// motion failed here (a target out of reach), its error kept as the outcome.
    pub fn before_step(&mut self, physics: &mut Physics) -> bool {
        let Some(motion) = &mut self.motion else {
            return false;
        };
        let (q, rate, dt) = match motion {
            Motion::Settle { q0, steps, .. } => (*q0, [0.0; 5], steps.dt),
            Motion::Command {
                steps,
                start_b,
                delta_b,
                previous,
                target,
                ..
            } => {
                let Steps { count, done, dt } = *steps;
                let target_b = match &mut self.command_delay {
                    None => *start_b + *delta_b * ((done + 1) as f64 / count as f64),
                    Some(delay) => self.start_b + delay.acting_at(self.clock.now_s() + dt),
                };
                let q = match self
                    .model
                    .ik_tool_down(target_b, 0.0, Elbow::Up)
                    .map_err(|error| WorldError::Unreachable {
                        time_s: self.clock.now_s(),
                        error,
                    }) {
                    Ok(q) => q,
                    Err(error) => {
                        self.end_motion(Err(error));
                        return false;
                    }
                };
                *target = q;
                let rate = std::array::from_fn(|j| (q[j] - previous[j]) / dt);
                (q, rate, dt)
            }
        };
        self.arm.set_targets(physics, &q, &rate, dt);
        self.arm.before_step(physics, dt);
        true
    }

    /// Takes in the step rapier has just made: the arm's state after it, the sensor's sample,
    /// the clock; at the motion's last step, what it leaves (the tare, the ground truth).
    pub fn after_step(&mut self, physics: &Physics) {
        let Some(motion) = &mut self.motion else {
            return;
        };
        self.arm.after_step(physics);
        self.encoders = self.arm.joint_angles(physics);
        self.motor_angles = self.arm.motor_angles(physics);
        self.link_angles = self.arm.link_angles(physics);
        let finite = self.arm.is_finite(physics);
        match motion {
            Motion::Settle {
                steps,
                averaged,
                sum,
                ..
            } => {
                let dt = steps.dt;
                self.last_step_s = dt;
                let t = (steps.done + 1) as f64 * dt;
                self.sensor.step(t, dt, &self.arm.flexure_wrench_s(physics));
                if steps.done + *averaged >= steps.count {
                    let raw = self.sensor.raw_reading();
                    sum.force += raw.force;
                    sum.torque += raw.torque;
                }
                steps.done += 1;
                if !finite {
                    self.end_motion(Err(WorldError::NonFinite { time_s: t }));
                } else if let Some(error) = self.arm.following_error() {
                    self.end_motion(Err(WorldError::FollowingError { time_s: 0.0, error }));
                } else if steps.done == steps.count {
                    if self.config.tare {
                        let n = *averaged as f64;
                        self.sensor.tare(&Wrench {
                            force: sum.force / n,
                            torque: sum.torque / n,
                        });
                    }
                    if let Some(delay) = &mut self.sensor_delay {
                        delay.record(0.0, self.sensor.reading());
                    }
                    self.finish_motion(physics);
                }
            }
            Motion::Command {
                steps,
                start_b,
                delta_b,
                previous,
                target,
                error_sum,
            } => {
                let dt = steps.dt;
                self.last_step_s = dt;
                self.clock.advance(1, dt);
                self.physics_steps += 1;
                // The sensor's clock started at power-up, before the settling.
                let sensor_time = self.config.settle_s + self.clock.now_s();
                self.sensor
                    .step(sensor_time, dt, &self.arm.flexure_wrench_s(physics));
                let time_s = self.clock.now_s();
                if let Some(delay) = &mut self.sensor_delay {
                    delay.record(time_s, self.sensor.reading());
                }
                if !finite {
                    self.end_motion(Err(WorldError::NonFinite { time_s }));
                    return;
                }
                if let Some(error) = self.arm.following_error() {
                    self.end_motion(Err(WorldError::FollowingError { time_s, error }));
                    return;
                }
                for j in 0..5 {
                    error_sum[j] += self.encoders[j] - target[j];
                }
                *previous = *target;
                steps.done += 1;
                if steps.done == steps.count {
                    self.servo_error_q = error_sum.map(|sum| sum / steps.count as f64);
                    self.target_b = *start_b + *delta_b;
                    self.finish_motion(physics);
                }
            }
        }
    }

    fn finish_motion(&mut self, physics: &Physics) {
        self.truth = self.truth_now(physics);
        self.end_motion(Ok(()));
    }

    fn end_motion(&mut self, outcome: Result<(), WorldError>) {
        self.motion = None;
        self.outcome = Some(outcome);
    }

    /// How the last motion ended, once it has (then taken): `Ok` or the error that ended it.
    pub fn take_outcome(&mut self) -> Option<Result<(), WorldError>> {
        self.outcome.take()
    }

    fn truth_now(&self, physics: &Physics) -> Truth {
        Truth {
            contact_force_t: self
                .base_from_task
                .inverse_transform_vector(&self.arm.contact_force_b(physics, self.last_step_s)),
            probe_centre_t: self
                .base_from_task
                .inverse_transform_point(&self.arm.probe_centre_b(physics)),
        }
    }

    /// What it put in its world's sets, for a world that drops it.
    pub(crate) fn handles(&self) -> RigHandles {
        let probe = self.arm.probe();
        RigHandles {
            bodies: self.arm.bodies(),
            probe: probe.collider(),
            wall: probe.wall(),
        }
    }

    /// The sensor's reading before tare (what its ADC holds), sensor frame, about its origin.
    pub fn raw_wrench_s(&self) -> Wrench {
        self.sensor.raw_reading()
    }

    /// The pose of every URDF link frame as simulated in `physics`, base frame (m), by link
    /// name: what a viewer draws.
    pub fn link_poses_b(&self, physics: &Physics) -> Vec<(&str, Isometry3<f64>)> {
        self.arm.link_poses_b(physics)
    }

    /// The workpiece frame in the robot base frame.
    pub fn base_from_task(&self) -> Isometry3<f64> {
        self.base_from_task
    }

    /// The joint angles as simulated, rad, base to wrist roll: what the encoders read (in
    /// whole counts where the drives count them).
    pub fn joint_angles(&self) -> [f64; 5] {
        self.encoders
    }

    /// The motors' angles, rad, base to wrist roll: what exact encoders would read (the
    /// encoders' own on the ideal arm) — ground truth behind [`Self::joint_angles`].
    pub fn motor_angles(&self) -> [f64; 5] {
        self.motor_angles
    }

    /// The links' angles, rad, base to wrist roll: where the links are, beyond the
    /// transmissions' backlash and give (the encoders' own on the ideal arm) — ground truth.
    pub fn link_angles(&self) -> [f64; 5] {
        self.link_angles
    }

    /// How far the joint servos left the tool centre from where they were commanded over the
    /// last control period: the encoders' tool centre minus the commanded one, averaged over
    /// the period's physics steps (a box filter before the period's sampling), task frame,
    /// m. Mapped from the mean joint-angle error through the tool-centre Jacobian, which is
    /// exact to first order in errors of micro-radians.
    pub fn servo_tracking_error_t(&self) -> Vector3<f64> {
        let error_b =
            self.model.tool_centre_jacobian(&self.encoders) * Vector5::from(self.servo_error_q);
        self.base_from_task.inverse_transform_vector(&error_b)
    }

    /// Physics steps taken since the run started.
    pub fn physics_steps(&self) -> u64 {
        self.physics_steps
    }

    /// The true force the wall exerted on the tool over the last step of the last motion
    /// (from the solver's contact impulses), task frame, N — the ground truth the sensor
    /// reading is compared with.
    pub fn contact_force_t(&self) -> Vector3<f64> {
        self.truth.contact_force_t
    }

    /// Where the probe's centre was at the end of the last motion (the tool body as
    /// simulated, flexure deflection and all), task frame, m — the ground truth behind the
    /// encoder-based tool centre.
    pub fn probe_centre_t(&self) -> Point3<f64> {
        self.truth.probe_centre_t
    }
}

impl GroundTruth for Rig {
    fn true_contact_force_t(&self) -> Vector3<f64> {
        self.contact_force_t()
    }

    fn true_probe_centre_t(&self) -> Point3<f64> {
        self.probe_centre_t()
    }
}

impl HardwareInterface for Rig {
    type Error = WorldError;

    /// The encoder-based tool pose (or, with [`ToolPosition::Probe`], the probe's centre as
    /// the motion left it) and the sensor reading, task frame; the error that ended
    /// the last motion, if one did. Reading with a motion still under way is an error: the
    /// world has not stepped it yet.
    fn read(&mut self) -> Result<Measurement, WorldError> {
        if self.motion.is_some() {
            return Err(WorldError::MotionUnderWay {
                time_s: self.clock.now_s(),
            });
        }
        if let Some(Err(error)) = self.outcome.take() {
            return Err(error);
        }
        let pose = self.model.fk(&self.encoders);
        let task_from_base = self.base_from_task.inverse();
        Ok(Measurement {
            time_s: self.clock.now_s(),
            tool_centre_t: match self.config.tool_position {
                ToolPosition::Encoders => {
                    task_from_base * Point3::from(pose.tool_centre.translation.vector)
                }
                ToolPosition::Probe => self.truth.probe_centre_t,
            },
            pose_t_s: task_from_base * pose.sensor,
            wrench_s: match &mut self.sensor_delay {
                Some(delay) => delay.reading_at(self.clock.now_s()),
                None => self.sensor.reading(),
            },
        })
    }

    /// Starts the command's motion: the ramped tool-centre target split into the fewest
    /// equal physics steps no longer than the configured one, each through the inverse
    /// kinematics to joint targets. Fails at once if the ramp's start is out of reach; a
    /// later target out of reach ends the motion with that error.
    fn write(&mut self, command: &CartesianCommand) -> Result<(), WorldError> {
        if self.motion.is_some() {
            return Err(WorldError::MotionUnderWay {
                time_s: self.clock.now_s(),
            });
        }
        self.outcome = None;
        let (count, dt) = physics_steps(command.duration_s, self.config.physics_step_s);
        let start_b = self.target_b;
        let delta_b = self
            .base_from_task
            .transform_vector(&command.displacement_t);
        // The servos start from what acts now: the commands written so far, or with a delay
        // those that have reached them.
        let acting_b = match &mut self.command_delay {
            None => start_b,
            Some(delay) => {
                let now_s = self.clock.now_s();
                let acting_b = self.start_b + delay.acting_at(now_s);
                delay.push(now_s, command.duration_s, delta_b);
                acting_b
            }
        };
        let previous = self
            .model
            .ik_tool_down(acting_b, 0.0, Elbow::Up)
            .map_err(|error| WorldError::Unreachable {
                time_s: self.clock.now_s(),
                error,
            })?;
        self.motion = Some(Motion::Command {
            steps: Steps { count, done: 0, dt },
            start_b,
            delta_b,
            previous,
            target: previous,
            error_sum: [0.0; 5],
        });
        Ok(())
    }
}

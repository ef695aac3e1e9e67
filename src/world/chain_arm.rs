//! The fast plant (`arm = "chain"`, the default): the arm's rigid-body dynamics stepped in
//! fixed-size arithmetic ([`ChainDynamics`]), the joint servos solved implicitly at the end
//! of the step as rapier's force-based motors are; the contact kept in rapier, in a small
//! world of the probe, its flexure and the wall, whose sensor body follows the flange
//! kinematically. The flexure's force on the flange goes back into the arm's dynamics at the
//! probe centre, one step late: the flexure (5 kN/m) is over a hundred times softer than the
//! servoed arm at the wrist, so the lag is well inside the step's own error.
//!
//! Why: rapier's generic multibody rebuilds and factorises a dynamic-size mass matrix with
//! allocations at every step, and its constraint solver iterates the motors, the flexure and
//! the contact together; five joints need none of that.

use nalgebra::{Isometry3, Matrix5, Translation3, Vector3, Vector5};
use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfRobot};

use super::contact::{CollisionSlot, Probe};
use super::joint_drive::{DriveState, FollowingError};
use super::physics::{GRAVITY_Z_M_S2, Physics, contact_softness, flexure_springs, rig_parameters};
use super::servo::{SERVO_DAMPING, SERVO_STIFFNESS, ServoIntegrators, ServoTargets};
use super::{SimulatedArm, WorldConfig, WorldError, convert, fuse};
use crate::controller::Wrench;
use crate::robot::{
    ArmModel, ChainDynamics, ChainPose, FIXED_JOINT_NAMES, JOINT_COUNT, LinkInertia,
};

/// Viscous damping of each joint, N·m·s/rad, implicit: rapier gives every angular joint of a
/// multibody this much by default (`MultibodyJoint::default_damping`), so the reference
/// carries it; the chain carries the same. Against the roll servo's 1 N·m·s/rad it is 10 %.
const JOINT_DAMPING_N_M_S_PER_RAD: f64 = 0.1;

/// What moves the joints.
enum Servos {
    /// The ideal arm's stiff servos, on the links' exact angles through rigid joints.
    Ideal {
        integrators: ServoIntegrators,
        targets: ServoTargets,
    },
    /// A real arm's joint drives: motors, encoders and transmissions.
    Drives(Box<DriveState>),
}

/// The arm as a fixed-size chain, the tool in a small rapier contact world.
pub struct ChainArm {
    dynamics: ChainDynamics,
    model: ArmModel,
    /// Joint angles, rad (the encoders).
    q: [f64; JOINT_COUNT],
    /// Joint rates, rad/s.
    qd: Vector5<f64>,
    /// The chain at `q`: what the next step's dynamics start from.
    pose: ChainPose,
    servos: Servos,
    /// Servo torque limits (URDF effort), N·m.
    effort: [f64; JOINT_COUNT],
    /// The sensor frame as a kinematic body that follows the flange.
    sensor_body: RigidBodyHandle,
    probe: Probe,
    flexure_stiffness: f64,
    flexure_damping: f64,
    /// The force the flexure exerted on the probe over the last step, base frame, N: its
    /// reaction loads the flange in the next step.
    flexure_force_b: Vector3<f64>,
}

impl ChainArm {
    /// The contact world's integration parameters for `config`: the rig's, with the contact
    /// softness scaled to the reference's contact mass (see
    /// [`reference_contact_mass_ratio`]).
    pub fn parameters(config: &WorldConfig) -> Result<IntegrationParameters, WorldError> {
        let robot = config.urdf.robot_with_probe(config.tool_radius_m)?;
        let tool = tool_link(&robot, config)?;
        let mut parameters = rig_parameters(
            config.physics_step_s,
            config.solver_substeps,
            config.solver_iterations,
        );
        let softness = contact_softness(reference_contact_mass_ratio(tool));
        parameters.contact_softness = softness;
        parameters.static_contact_softness = softness;
        Ok(parameters)
    }

    /// The arm at rest at joint angles `q0`, the probe hanging undeflected at the sensor, its
    /// bodies added to `physics` (made with [`Self::parameters`]) in collision slot `slot`.
    pub fn build(
        config: &WorldConfig,
        model: &ArmModel,
        q0: &[f64; JOINT_COUNT],
        physics: &mut Physics,
        slot: CollisionSlot,
    ) -> Result<Self, WorldError> {
        let rapier_error = |message: String| WorldError::RapierUrdf {
            file: config.urdf.name(),
            message,
        };
        let mut robot = config.urdf.robot_with_probe(config.tool_radius_m)?;
        let [sensor_mount, tool_mount, _] = FIXED_JOINT_NAMES;
        let tool = tool_link(&robot, config)?.clone();
        // The arm's links carry the sensor bolted to the flange; the tool rides the flexure.
        robot.joints.retain(|j| j.name != tool_mount);
        for link in &mut robot.links {
            link.collision.clear();
        }
        fuse::fuse_fixed_child(&mut robot, sensor_mount)
            .map_err(|e| rapier_error(format!("cannot fuse `{sensor_mount}`: {e}")))?;
        let dynamics = ChainDynamics::from_urdf(&robot, model.joints()).map_err(rapier_error)?;
        let effort = std::array::from_fn(|i| model.joints()[i].limits.effort);
        // With drives the arm starts as it stands after homing: the motors on their
        // encoders' targets, the links hanging on the transmissions.
        let (servos, q_link) = match config.drive.joints {
            None => (
                Servos::Ideal {
                    integrators: ServoIntegrators::default(),
                    targets: ServoTargets {
                        angle: *q0,
                        rate: [0.0; JOINT_COUNT],
                    },
                },
                *q0,
            ),
            Some(joints) => {
                let rest = dynamics.pose(q0);
                let gravity = Vector3::new(0.0, 0.0, GRAVITY_Z_M_S2);
                let hold = dynamics.inverse_dynamics(
                    &rest,
                    &Vector5::zeros(),
                    &Vector5::zeros(),
                    &gravity,
                );
                let (drives, q_link) = DriveState::new(
                    joints,
                    &dynamics.mass_matrix(&rest),
                    effort,
                    q0,
                    &hold.into(),
                    config.physics_step_s,
                );
                (Servos::Drives(Box::new(drives)), q_link)
            }
        };

        let sensor_b = convert::pose(&model.fk(&q_link).sensor);
        let sensor_body = physics.bodies.insert(
            RigidBodyBuilder::kinematic_position_based()
                .pose(sensor_b)
                .build(),
        );
        // The tool link alone, loaded as the reference loads it (mass properties, collider).
        let tool_only = urdf_rs::Robot {
            name: robot.name.clone(),
            links: vec![tool],
            joints: Vec::new(),
            materials: Vec::new(),
        };
        let handles = UrdfRobot::from_robot(
            &tool_only,
            UrdfLoaderOptions::default(),
            config.urdf.mesh_dir(),
        )
        .insert_using_impulse_joints(
            &mut physics.bodies,
            &mut physics.colliders,
            &mut physics.impulse_joints,
        );
        let loaded_tool = handles
            .links
            .first()
            .ok_or_else(|| rapier_error("link `tool` was not loaded".to_owned()))?;
        let tool_collider = loaded_tool
            .colliders
            .first()
            .map(|c| c.handle)
            .ok_or_else(|| rapier_error("link `tool` has no collision shape".to_owned()))?;
        let tool_body = loaded_tool.body;
        let mass = physics.bodies.get_mut(tool_body).map_or(0.1, |body| {
            body.set_body_type(RigidBodyType::Dynamic, true);
            *body.activation_mut() = RigidBodyActivation::cannot_sleep();
            // The flexure holds the tool's rotations to the sensor's: the body's own
            // locks, with its orientation set from the sensor's at every step.
            body.set_locked_axes(LockedAxes::ROTATION_LOCKED, true);
            body.set_position(sensor_b, true);
            f64::from(body.mass())
        });
        let k = config.flexure_stiffness_n_per_m;
        let damping = 2.0 * config.flexure_damping_ratio * (k * mass).sqrt();
        physics.impulse_joints.insert(
            sensor_body,
            tool_body,
            flexure_springs(k, damping, Pose::IDENTITY),
            true,
        );
        let probe = Probe::new(
            physics,
            (tool_body, tool_collider),
            k,
            super::sensor_to_tool_centre(model),
            slot,
        );
        let pose = dynamics.pose(&q_link);
        Ok(Self {
            dynamics,
            model: model.clone(),
            q: q_link,
            qd: Vector5::zeros(),
            pose,
            servos,
            effort,
            sensor_body,
            probe,
            flexure_stiffness: k,
            flexure_damping: damping,
            flexure_force_b: Vector3::zeros(),
        })
    }

    /// The sensor frame as the contact world `physics` holds it, base frame.
    fn sensor_b(&self, physics: &Physics) -> Isometry3<f64> {
        physics
            .bodies
            .get(self.sensor_body)
            .map_or(Isometry3::identity(), |body| {
                convert::isometry(body.position())
            })
    }

    /// How far the flexure has carried the tool from the sensor frame, base frame, m.
    fn deflection_b(&self, physics: &Physics) -> Vector3<f64> {
        physics
            .bodies
            .get(self.probe.body)
            .map_or(Vector3::zeros(), |tool| {
                convert::vector(tool.translation()) - self.sensor_b(physics).translation.vector
            })
    }
}

/// The joint rates q̇⁺ at the end of a step of `dt` (s), with `mass` M(q) (the joints'
/// implicit damping on its diagonal) and `momentum` M·q̇ plus the bias and load torques'
/// impulse over the step, the ideal servos aiming at `targets` from the links at `q` (rad)
/// within their `effort` limits (N·m): mass·q̇⁺ = momentum + the servos' impulse. The servos'
/// PD law is evaluated at the end of the step, τ = K(q* + dt·q̇* − q − dt·q̇⁺) + D(q̇* − q̇⁺),
/// as rapier's force-based motors impose it, and solved exactly in one Cholesky instead of
/// by constraint iterations. A servo whose torque would pass its limit holds the limit.
fn servoed_rates(
    targets: &ServoTargets,
    q: &[f64; JOINT_COUNT],
    effort: &[f64; JOINT_COUNT],
    mass: &Matrix5<f64>,
    momentum: &Vector5<f64>,
    dt: f64,
) -> Vector5<f64> {
    let mut saturated: [Option<f64>; JOINT_COUNT] = [None; JOINT_COUNT];
    loop {
        let mut lhs = *mass;
        let mut rhs = *momentum;
        for i in 0..JOINT_COUNT {
            match saturated[i] {
                Some(torque) => rhs[i] += torque * dt,
                None => {
                    let (k, d) = (SERVO_STIFFNESS[i], SERVO_DAMPING[i]);
                    lhs[(i, i)] += dt * (dt * k + d);
                    rhs[i] += dt * (k * (targets.angle[i] - q[i]) + (dt * k + d) * targets.rate[i]);
                }
            }
        }
        let Some(cholesky) = lhs.cholesky() else {
            return Vector5::repeat(f64::NAN);
        };
        let rates = cholesky.solve(&rhs);
        let mut changed = false;
        for i in 0..JOINT_COUNT {
            if saturated[i].is_some() {
                continue;
            }
            let (k, d) = (SERVO_STIFFNESS[i], SERVO_DAMPING[i]);
            let torque =
                k * (targets.angle[i] - q[i]) + (dt * k + d) * (targets.rate[i] - rates[i]);
            if torque.abs() > effort[i] {
                saturated[i] = Some(effort[i].copysign(torque));
                changed = true;
            }
        }
        if !changed {
            return rates;
        }
    }
}

/// The URDF's `tool` link (the probe).
fn tool_link<'a>(
    robot: &'a urdf_rs::Robot,
    config: &WorldConfig,
) -> Result<&'a urdf_rs::Link, WorldError> {
    robot
        .links
        .iter()
        .find(|l| l.name == "tool")
        .ok_or_else(|| WorldError::RapierUrdf {
            file: config.urdf.name(),
            message: "link `tool` not found".to_owned(),
        })
}

/// The probe's mass over the effective mass the reference's contact acts on, for a wall
/// normal across the tool axis (the two axes averaged). Here the tool only translates; in
/// the reference the solver lets it turn about its centre of mass as well (its flexure's
/// locked rotations are constraints like the contact), which lightens the contact by the
/// lever from that centre to the probe sphere: 1/m_eff = 1/m + (r × n)ᵀ I⁻¹ (r × n).
fn reference_contact_mass_ratio(tool: &urdf_rs::Link) -> f64 {
    let inertia = LinkInertia::from_urdf(&tool.inertial);
    let sphere = tool
        .collision
        .first()
        .map_or(Vector3::zeros(), |c| Vector3::from(c.origin.xyz.0));
    let lever = sphere - inertia.centre;
    let Some(inverse_inertia) = inertia.inertia.try_inverse() else {
        return 1.0;
    };
    let turning: f64 = [Vector3::x(), Vector3::y()]
        .iter()
        .map(|normal| {
            let arm = lever.cross(normal);
            arm.dot(&(inverse_inertia * arm))
        })
        .sum::<f64>()
        / 2.0;
    1.0 + inertia.mass * turning
}

impl SimulatedArm for ChainArm {
    fn probe(&self) -> &Probe {
        &self.probe
    }

    fn probe_mut(&mut self) -> &mut Probe {
        &mut self.probe
    }

    fn bodies(&self) -> Vec<RigidBodyHandle> {
        vec![self.sensor_body, self.probe.body]
    }

    fn link_poses_b(&self, physics: &Physics) -> Vec<(&str, Isometry3<f64>)> {
        let [_, tool_mount, tool_centre_mount] = FIXED_JOINT_NAMES;
        let deflection = Translation3::from(self.deflection_b(physics));
        let on_flexure = |name: &str| {
            self.model.fixed_joints().iter().any(|j| {
                (j.name == tool_mount || j.name == tool_centre_mount) && j.child_link == name
            })
        };
        self.model
            .link_poses(&self.q)
            .into_iter()
            .map(|link| {
                if on_flexure(link.name) {
                    (link.name, deflection * link.pose)
                } else {
                    (link.name, link.pose)
                }
            })
            .collect()
    }

    fn joint_angles(&self, _physics: &Physics) -> [f64; 5] {
        match &self.servos {
            Servos::Drives(drives) => drives.encoders(),
            Servos::Ideal { .. } => self.q,
        }
    }

    fn set_targets(&mut self, _physics: &mut Physics, q: &[f64; 5], rate: &[f64; 5], dt: f64) {
        match &mut self.servos {
            Servos::Drives(drives) => drives.set_targets(q, rate, dt),
            Servos::Ideal {
                integrators,
                targets,
            } => *targets = integrators.targets(q, rate, &self.q, dt),
        }
    }

    fn motor_angles(&self, _physics: &Physics) -> [f64; 5] {
        match &self.servos {
            Servos::Drives(drives) => drives.motor_angles(),
            Servos::Ideal { .. } => self.q,
        }
    }

    fn link_angles(&self, _physics: &Physics) -> [f64; 5] {
        self.q
    }

    fn following_error(&self) -> Option<FollowingError> {
        match &self.servos {
            Servos::Drives(drives) => drives.tripped(),
            Servos::Ideal { .. } => None,
        }
    }

    fn before_step(&mut self, physics: &mut Physics, dt: f64) {
        let pose = &self.pose;
        // The joints' damping is implicit: −d·q̇⁺ over the step puts dt·d on the diagonal.
        let mass = self.dynamics.mass_matrix(pose);
        let damped = mass + Matrix5::identity() * (dt * JOINT_DAMPING_N_M_S_PER_RAD);
        let gravity = Vector3::new(0.0, 0.0, GRAVITY_Z_M_S2);
        let bias = self
            .dynamics
            .inverse_dynamics(pose, &self.qd, &Vector5::zeros(), &gravity);
        let load = pose
            .torques_of_force_on_last_link(&self.probe.centre_b(physics), &-self.flexure_force_b);
        let momentum = mass * self.qd + (load - bias) * dt;
        self.qd = match &mut self.servos {
            Servos::Drives(drives) => drives.step(&damped, &momentum, &self.q, dt),
            Servos::Ideal { targets, .. } => {
                servoed_rates(targets, &self.q, &self.effort, &damped, &momentum, dt)
            }
        };
        for i in 0..JOINT_COUNT {
            self.q[i] += self.qd[i] * dt;
        }

        self.pose = self.dynamics.pose(&self.q);
        let sensor_end =
            convert::pose(&(self.pose.links[JOINT_COUNT - 1] * self.model.flange_to_sensor()));
        let sensor_start = physics
            .bodies
            .get(self.sensor_body)
            .map(|sensor| sensor.position().rotation);
        if let (Some(rotation), Some(tool)) =
            (sensor_start, physics.bodies.get_mut(self.probe.body))
        {
            tool.set_rotation(rotation, false);
        }
        if let Some(sensor) = physics.bodies.get_mut(self.sensor_body) {
            sensor.set_next_kinematic_position(sensor_end);
        }
    }

    fn after_step(&mut self, physics: &Physics) {
        // The flexure's spring and damper at the end of the step: the force its implicit
        // motors applied over it.
        let (Some(tool), Some(sensor)) = (
            physics.bodies.get(self.probe.body),
            physics.bodies.get(self.sensor_body),
        ) else {
            return;
        };
        let relative_velocity = convert::vector(tool.linvel())
            - convert::vector(sensor.velocity_at_point(tool.translation()));
        self.flexure_force_b = -self.deflection_b(physics) * self.flexure_stiffness
            - relative_velocity * self.flexure_damping;
    }

    fn flexure_wrench_s(&self, physics: &Physics) -> Wrench {
        self.probe
            .flexure_wrench_s(physics, &self.sensor_b(physics))
    }

    fn is_finite(&self, physics: &Physics) -> bool {
        self.qd.iter().all(|x| x.is_finite()) && self.probe.is_finite(physics)
    }
}

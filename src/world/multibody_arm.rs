//! The reference plant (`arm = "multibody"`): the whole rig in one rapier world, the arm a
//! rapier multibody servoed by rapier's joint motors, the tool on an impulse-joint flexure.

use nalgebra::Isometry3;
use rapier3d::prelude::*;

use super::contact::{CollisionSlot, Probe};
use super::physics::{Physics, UrdfMultibody, flexure_joint, rig_parameters};
use super::servo::{SERVO_DAMPING, SERVO_STIFFNESS, ServoIntegrators};
use super::{SimulatedArm, WorldConfig, WorldError};
use super::{convert, fuse};
use crate::controller::Wrench;
use crate::robot::{ArmModel, FIXED_JOINT_NAMES};

/// The reference plant's arm: the URDF loaded by rapier3d-urdf into a fixed-base multibody,
/// its joints servoed by rapier's force-based motors, with the tool on an impulse-joint
/// flexure in the same rapier world.
pub struct MultibodyArm {
    /// Every URDF link by name, with the body that carries it and the link frame in that
    /// body's frame (the tool's body is the flexure-borne probe; `ft_sensor` rides on the
    /// flange).
    links: Vec<(String, RigidBodyHandle, Isometry3<f64>)>,
    /// The five servoed links, base … roll.
    joint_bodies: [RigidBodyHandle; 5],
    effort: [f64; 5],
    integrators: ServoIntegrators,
    /// The flange: the sensor's body.
    flange_body: RigidBodyHandle,
    /// The sensor frame S in the flange frame.
    flange_to_sensor: Isometry3<f64>,
    probe: Probe,
}

impl MultibodyArm {
    /// The rapier world's integration parameters for `config`: the rig's.
    pub fn parameters(config: &WorldConfig) -> IntegrationParameters {
        rig_parameters(
            config.physics_step_s,
            config.solver_substeps,
            config.solver_iterations,
        )
    }

    /// Loads the URDF into `physics` (made with [`Self::parameters`]) with its joints at
    /// `q0`, the tool split off onto the flexure, its probe in collision slot `slot`.
    pub fn build(
        config: &WorldConfig,
        model: &ArmModel,
        q0: &[f64; 5],
        physics: &mut Physics,
        slot: CollisionSlot,
    ) -> Result<Self, WorldError> {
        let rapier_error = |message: String| WorldError::RapierUrdf {
            file: config.urdf.name(),
            message,
        };
        let mut robot = config.urdf.robot_with_probe(config.tool_radius_m)?;
        let [sensor_mount, tool_mount, _] = FIXED_JOINT_NAMES;
        // The tool hangs on the flexure, not on a fixed joint.
        robot.joints.retain(|j| j.name != tool_mount);
        // Only the probe touches anything: the other links' collision shapes would only be
        // carried through the broad phase every step.
        for link in robot.links.iter_mut().filter(|l| l.name != "tool") {
            link.collision.clear();
        }
        // The sensor body is bolted to the flange: one body, one multibody link fewer.
        let flange_to_sensor = fuse::fuse_fixed_child(&mut robot, sensor_mount)
            .map_err(|e| rapier_error(format!("cannot fuse `{sensor_mount}`: {e}")))?;
        let loaded = UrdfMultibody::insert(
            &robot,
            config.urdf.mesh_dir(),
            &mut physics.bodies,
            &mut physics.colliders,
            &mut physics.multibody_joints,
        );
        let link_of = |name: &str| {
            UrdfMultibody::link_in(&loaded, name)
                .ok_or_else(|| rapier_error(format!("link `{name}` was not loaded")))
        };
        let body_of = |name: &str| link_of(name).map(|link| link.body);
        let joint_bodies = [
            body_of(&model.joints()[0].child_link)?,
            body_of(&model.joints()[1].child_link)?,
            body_of(&model.joints()[2].child_link)?,
            body_of(&model.joints()[3].child_link)?,
            body_of(&model.joints()[4].child_link)?,
        ];
        let flange_body = joint_bodies[4];
        let tool = link_of("tool")?;
        let tool_body = tool.body;
        let tool_collider = tool
            .colliders
            .first()
            .map(|c| c.handle)
            .ok_or_else(|| rapier_error("link `tool` has no collision shape".to_owned()))?;
        let links = loaded
            .iter()
            .map(|(name, link)| (name.clone(), link.body, Isometry3::identity()))
            .chain([("ft_sensor".to_owned(), flange_body, flange_to_sensor)])
            .collect();

        let effort = std::array::from_fn(|i| model.joints()[i].limits.effort);
        let probe = Probe::new(
            physics,
            (tool_body, tool_collider),
            config.flexure_stiffness_n_per_m,
            super::sensor_to_tool_centre(model),
            slot,
        );
        let mut arm = Self {
            links,
            joint_bodies,
            effort,
            integrators: ServoIntegrators::default(),
            flange_body,
            flange_to_sensor,
            probe,
        };
        arm.set_configuration(physics, model, q0);
        arm.add_flexure(physics, config);
        Ok(arm)
    }

    /// Places the joints at `q` (rapier has no initial-configuration API: displace the
    /// coordinates, rerun forward kinematics, move the bodies), and the tool on the sensor.
    fn set_configuration(&mut self, physics: &mut Physics, model: &ArmModel, q: &[f64; 5]) {
        let Some(link) = physics
            .multibody_joints
            .rigid_body_link(self.joint_bodies[0])
            .copied()
        else {
            return;
        };
        let assembly: Vec<usize> = self
            .joint_bodies
            .iter()
            .filter_map(|b| physics.multibody_joints.rigid_body_link(*b))
            .filter_map(|l| {
                physics
                    .multibody_joints
                    .get_multibody(l.multibody)?
                    .link(l.id)
            })
            .map(|l| l.assembly_id())
            .collect();
        if let Some(multibody) = physics.multibody_joints.get_multibody_mut(link.multibody) {
            let mut displacement: Vec<Real> = vec![0.0; multibody.ndofs()];
            for (dof, angle) in assembly.iter().zip(q) {
                displacement[*dof] = *angle as Real;
            }
            multibody.apply_displacements(&displacement);
            multibody.generalized_velocity_mut().fill(0.0);
            multibody.forward_kinematics(&physics.bodies, true);
            multibody.update_rigid_bodies(&mut physics.bodies, true);
        }
        let sensor_pose = convert::pose(&model.fk(q).sensor);
        if let Some(tool) = physics.bodies.get_mut(self.probe.body) {
            tool.set_body_type(RigidBodyType::Dynamic, true);
            *tool.activation_mut() = RigidBodyActivation::cannot_sleep();
            tool.set_position(sensor_pose, true);
        }
    }

    /// The flexure: three linear springs of stiffness k (rotations locked) between the
    /// sensor face and the tool, critically-ish damped with the tool's mass.
    fn add_flexure(&mut self, physics: &mut Physics, config: &WorldConfig) {
        let k = config.flexure_stiffness_n_per_m;
        let mass = physics
            .bodies
            .get(self.probe.body)
            .map_or(0.1, |b| b.mass() as f64);
        let c = 2.0 * config.flexure_damping_ratio * (k * mass).sqrt();
        let joint = flexure_joint(k, c, convert::pose(&self.flange_to_sensor));
        physics
            .impulse_joints
            .insert(self.flange_body, self.probe.body, joint, true);
    }
}

impl SimulatedArm for MultibodyArm {
    fn probe(&self) -> &Probe {
        &self.probe
    }

    fn probe_mut(&mut self) -> &mut Probe {
        &mut self.probe
    }

    fn bodies(&self) -> Vec<RigidBodyHandle> {
        let mut bodies: Vec<RigidBodyHandle> = Vec::new();
        for (_, body, _) in &self.links {
            if !bodies.contains(body) {
                bodies.push(*body);
            }
        }
        bodies
    }

    fn link_poses_b(&self, physics: &Physics) -> Vec<(&str, Isometry3<f64>)> {
        self.links
            .iter()
            .filter_map(|(name, handle, body_to_link)| {
                let body = physics.bodies.get(*handle)?;
                Some((
                    name.as_str(),
                    convert::isometry(body.position()) * body_to_link,
                ))
            })
            .collect()
    }

    fn joint_angles(&self, physics: &Physics) -> [f64; 5] {
        std::array::from_fn(|i| {
            physics
                .multibody_joints
                .rigid_body_link(self.joint_bodies[i])
                .and_then(|l| {
                    physics
                        .multibody_joints
                        .get_multibody(l.multibody)?
                        .link(l.id)
                })
                .map_or(f64::NAN, |link| link.joint().coords()[3] as f64)
        })
    }

    fn set_targets(&mut self, physics: &mut Physics, q: &[f64; 5], rate: &[f64; 5], dt: f64) {
        let measured = self.joint_angles(physics);
        let targets = self.integrators.targets(q, rate, &measured, dt);
        for i in 0..5 {
            let Some(link) = physics
                .multibody_joints
                .rigid_body_link(self.joint_bodies[i])
                .copied()
            else {
                continue;
            };
            let Some(link) = physics
                .multibody_joints
                .get_multibody_mut(link.multibody)
                .and_then(|m| m.link_mut(link.id))
            else {
                continue;
            };
            link.joint
                .data
                .set_motor(
                    JointAxis::AngX,
                    targets.angle[i] as Real,
                    targets.rate[i] as Real,
                    SERVO_STIFFNESS[i] as Real,
                    SERVO_DAMPING[i] as Real,
                )
                .set_motor_model(JointAxis::AngX, MotorModel::ForceBased)
                .set_motor_max_force(JointAxis::AngX, self.effort[i] as Real);
        }
    }

    /// rapier's motors carry the arm: nothing to do outside rapier's step.
    fn before_step(&mut self, _physics: &mut Physics, _dt: f64) {}

    fn after_step(&mut self, _physics: &Physics) {}

    fn flexure_wrench_s(&self, physics: &Physics) -> Wrench {
        let Some(flange) = physics.bodies.get(self.flange_body) else {
            return Wrench::default();
        };
        let sensor_b = convert::isometry(flange.position()) * self.flange_to_sensor;
        self.probe.flexure_wrench_s(physics, &sensor_b)
    }

    fn is_finite(&self, physics: &Physics) -> bool {
        self.probe.is_finite(physics)
    }
}

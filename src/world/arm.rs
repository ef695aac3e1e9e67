//! The rapier side of the world: bodies, joints, servos, the flexure, stepping.

use nalgebra::{Isometry3, Point3, Vector3};
use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

use super::physics::{Physics, flexure_joint, rig_parameters};
use super::{WorldConfig, WorldError, tool_groups, workpiece_groups};
use super::{convert, fuse};
use crate::controller::Wrench;
use crate::robot::{ArmModel, FIXED_JOINT_NAMES};
use crate::workpiece::Workpiece;

/// Joint servo gains (stiffness N·m/rad, damping N·m·s/rad) per axis, base … roll: chosen
/// for about 50–200 Hz joint bandwidth with the URDF inertias, as a stiff harmonic-drive
/// servo. The URDF effort is the torque limit.
const SERVO_STIFFNESS: [f64; 5] = [2.0e5, 2.0e5, 1.0e5, 2.0e4, 2.0e3];
const SERVO_DAMPING: [f64; 5] = [1.5e3, 1.0e3, 4.0e2, 30.0, 1.0];
/// Integral time of the servos' integral action, s: removes the gravity sag.
const SERVO_INTEGRAL_TIME_S: f64 = 0.1;

/// Handles and state of the simulated arm.
pub struct Arm {
    physics: Physics,
    /// Every URDF link by name, with the body that carries it and the link frame in that
    /// body's frame (the tool's body is the flexure-borne probe; `ft_sensor` rides on the
    /// flange).
    links: Vec<(String, RigidBodyHandle, Isometry3<f64>)>,
    /// The five servoed links, base … roll.
    joint_bodies: [RigidBodyHandle; 5],
    effort: [f64; 5],
    integral: [f64; 5],
    /// The flange: the sensor's body.
    flange_body: RigidBodyHandle,
    /// The sensor frame S in the flange frame.
    flange_to_sensor: Isometry3<f64>,
    tool_body: RigidBodyHandle,
    tool_collider: ColliderHandle,
    wall_collider: Option<ColliderHandle>,
    flexure_stiffness: f64,
    /// Tool-centre offset in the tool/sensor frame, m.
    sensor_to_tool_centre: Vector3<f64>,
}

impl Arm {
    /// Loads the URDF into rapier with its joints at `q0`, the tool split off onto the
    /// flexure.
    pub fn build(
        config: &WorldConfig,
        model: &ArmModel,
        q0: &[f64; 5],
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
        let options = UrdfLoaderOptions {
            make_roots_fixed: true,
            ..UrdfLoaderOptions::default()
        };
        let urdf_robot = UrdfRobot::from_robot(&robot, options, config.urdf.mesh_dir());
        let link_names: Vec<String> = urdf_robot
            .links
            .iter()
            .map(|l| robot.links[l.urdf_link_index].name.clone())
            .collect();

        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut multibody_joints = MultibodyJointSet::new();
        let handles = urdf_robot.insert_using_multibody_joints(
            &mut bodies,
            &mut colliders,
            &mut multibody_joints,
            UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
        );
        let body_of = |name: &str| {
            link_names
                .iter()
                .position(|n| n == name)
                .map(|i| handles.links[i].body)
                .ok_or_else(|| rapier_error(format!("link `{name}` was not loaded")))
        };
        let joint_bodies = [
            body_of(&model.joints()[0].child_link)?,
            body_of(&model.joints()[1].child_link)?,
            body_of(&model.joints()[2].child_link)?,
            body_of(&model.joints()[3].child_link)?,
            body_of(&model.joints()[4].child_link)?,
        ];
        let flange_body = joint_bodies[4];
        let tool_body = body_of("tool")?;
        let tool_index = link_names.iter().position(|n| n == "tool").unwrap_or(0);
        let links = link_names
            .iter()
            .zip(&handles.links)
            .map(|(name, link)| (name.clone(), link.body, Isometry3::identity()))
            .chain([("ft_sensor".to_owned(), flange_body, flange_to_sensor)])
            .collect();

        // A servoed arm never sleeps: a sleeping island would ignore new motor targets.
        for link in &handles.links {
            if let Some(body) = bodies.get_mut(link.body) {
                *body.activation_mut() = RigidBodyActivation::cannot_sleep();
            }
        }
        // The probe touches the workpiece, and nothing else.
        let tool_collider = handles.links[tool_index]
            .colliders
            .first()
            .map(|c| c.handle)
            .ok_or_else(|| rapier_error("link `tool` has no collision shape".to_owned()))?;
        if let Some(c) = colliders.get_mut(tool_collider) {
            c.set_collision_groups(tool_groups());
        }

        let effort = std::array::from_fn(|i| model.joints()[i].limits.effort);
        let parameters = rig_parameters(
            config.physics_step_s,
            config.solver_substeps,
            config.solver_iterations,
        );
        let mut arm = Self {
            physics: Physics::new(parameters, bodies, colliders, multibody_joints),
            links,
            joint_bodies,
            effort,
            integral: [0.0; 5],
            flange_body,
            flange_to_sensor,
            tool_body,
            tool_collider,
            wall_collider: None,
            flexure_stiffness: config.flexure_stiffness_n_per_m,
            sensor_to_tool_centre: (model.flange_to_sensor().inverse()
                * model.flange_to_tool_centre())
            .translation
            .vector,
        };
        arm.set_configuration(model, q0);
        arm.add_flexure(config);
        Ok(arm)
    }

    /// The pose of every URDF link frame as simulated, base frame, by link name.
    pub fn link_poses_b(&self) -> impl Iterator<Item = (&str, Isometry3<f64>)> {
        self.links
            .iter()
            .filter_map(|(name, handle, body_to_link)| {
                let body = self.physics.bodies.get(*handle)?;
                Some((
                    name.as_str(),
                    convert::isometry(body.position()) * body_to_link,
                ))
            })
    }

    /// Places the joints at `q` (rapier has no initial-configuration API: displace the
    /// coordinates, rerun forward kinematics, move the bodies), and the tool on the sensor.
    fn set_configuration(&mut self, model: &ArmModel, q: &[f64; 5]) {
        let Some(link) = self
            .physics
            .multibody_joints
            .rigid_body_link(self.joint_bodies[0])
            .copied()
        else {
            return;
        };
        let assembly: Vec<usize> = self
            .joint_bodies
            .iter()
            .filter_map(|b| self.physics.multibody_joints.rigid_body_link(*b))
            .filter_map(|l| {
                self.physics
                    .multibody_joints
                    .get_multibody(l.multibody)?
                    .link(l.id)
            })
            .map(|l| l.assembly_id())
            .collect();
        if let Some(multibody) = self
            .physics
            .multibody_joints
            .get_multibody_mut(link.multibody)
        {
            let mut displacement: Vec<Real> = vec![0.0; multibody.ndofs()];
            for (dof, angle) in assembly.iter().zip(q) {
                displacement[*dof] = *angle as Real;
            }
            multibody.apply_displacements(&displacement);
            multibody.generalized_velocity_mut().fill(0.0);
            multibody.forward_kinematics(&self.physics.bodies, true);
            multibody.update_rigid_bodies(&mut self.physics.bodies, true);
        }
        let sensor_pose = convert::pose(&model.fk(q).sensor);
        if let Some(tool) = self.physics.bodies.get_mut(self.tool_body) {
            tool.set_body_type(RigidBodyType::Dynamic, true);
            *tool.activation_mut() = RigidBodyActivation::cannot_sleep();
            tool.set_position(sensor_pose, true);
        }
    }

    /// The flexure: three linear springs of stiffness k (rotations locked) between the
    /// sensor face and the tool, critically-ish damped with the tool's mass.
    fn add_flexure(&mut self, config: &WorldConfig) {
        let k = config.flexure_stiffness_n_per_m;
        let mass = self
            .physics
            .bodies
            .get(self.tool_body)
            .map_or(0.1, |b| b.mass() as f64);
        let c = 2.0 * config.flexure_damping_ratio * (k * mass).sqrt();
        let joint = flexure_joint(k, c, convert::pose(&self.flange_to_sensor));
        self.physics
            .impulse_joints
            .insert(self.flange_body, self.tool_body, joint, true);
    }

    /// Adds the workpiece wall as a fixed collider at `base_from_task`, with Coulomb
    /// friction `friction` against the probe: both colliders carry μ and combine by `Min`,
    /// so the pair's coefficient is μ exactly (one coefficient, no static/dynamic split).
    pub fn add_workpiece(
        &mut self,
        workpiece: &Workpiece,
        base_from_task: Isometry3<f64>,
        friction: f64,
    ) -> Result<(), WorldError> {
        let shape = workpiece.wall_collider_shape()?;
        let collider = ColliderBuilder::new(shape)
            .position(convert::pose(&base_from_task))
            .collision_groups(workpiece_groups())
            .friction(friction as Real)
            .friction_combine_rule(CoefficientCombineRule::Min)
            .build();
        self.wall_collider = Some(self.physics.colliders.insert(collider));
        if let Some(tool) = self.physics.colliders.get_mut(self.tool_collider) {
            tool.set_friction(friction as Real);
            tool.set_friction_combine_rule(CoefficientCombineRule::Min);
        }
        Ok(())
    }

    /// The joint angles (ideal encoders), rad.
    pub fn joint_angles(&self) -> [f64; 5] {
        std::array::from_fn(|i| {
            self.physics
                .multibody_joints
                .rigid_body_link(self.joint_bodies[i])
                .and_then(|l| {
                    self.physics
                        .multibody_joints
                        .get_multibody(l.multibody)?
                        .link(l.id)
                })
                .map_or(f64::NAN, |link| link.joint().coords()[3] as f64)
        })
    }

    /// Sets each servo's target angle and rate for the next step, with integral action.
    pub fn set_targets(&mut self, q: &[f64; 5], rate: &[f64; 5], dt: f64) {
        let measured = self.joint_angles();
        for i in 0..5 {
            self.integral[i] += (q[i] - measured[i]) * dt / SERVO_INTEGRAL_TIME_S;
            let target = q[i] + self.integral[i];
            let Some(link) = self
                .physics
                .multibody_joints
                .rigid_body_link(self.joint_bodies[i])
                .copied()
            else {
                continue;
            };
            let Some(link) = self
                .physics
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
                    target as Real,
                    rate[i] as Real,
                    SERVO_STIFFNESS[i] as Real,
                    SERVO_DAMPING[i] as Real,
                )
                .set_motor_model(JointAxis::AngX, MotorModel::ForceBased)
                .set_motor_max_force(JointAxis::AngX, self.effort[i] as Real);
        }
    }

    /// One physics step.
    pub fn step(&mut self, dt: f64) {
        self.physics.parameters.dt = dt as Real;
        self.physics.step();
    }

    /// The wrench the tool applies to the sensor through the flexure, in the sensor frame
    /// about its origin: k times the deflection (what a strain gauge sees); the torque is the
    /// lever to the probe centre, through which a frictionless contact force acts, crossed
    /// with that force.
    pub fn flexure_wrench_s(&self) -> Wrench {
        let (Some(flange), Some(tool)) = (
            self.physics.bodies.get(self.flange_body),
            self.physics.bodies.get(self.tool_body),
        ) else {
            return Wrench::default();
        };
        let sensor_pose = convert::isometry(flange.position()) * self.flange_to_sensor;
        let tool_origin = convert::point(tool.position().translation);
        let deflection = sensor_pose.inverse_transform_point(&tool_origin).coords;
        let force = deflection * self.flexure_stiffness;
        Wrench {
            force,
            torque: self.sensor_to_tool_centre.cross(&force),
        }
    }

    /// The probe's centre as simulated, base frame, m.
    pub fn probe_centre_b(&self) -> Point3<f64> {
        self.physics
            .bodies
            .get(self.tool_body)
            .map_or(Point3::origin(), |tool| {
                convert::isometry(tool.position()) * Point3::from(self.sensor_to_tool_centre)
            })
    }

    /// The contact force the wall exerts on the tool, base frame, N, from the solver's
    /// impulses over the last step: the normal impulses along the manifolds' normals plus
    /// every contact point's friction impulse.
    pub fn contact_force_b(&self, dt: f64) -> Vector3<f64> {
        let Some(wall) = self.wall_collider else {
            return Vector3::zeros();
        };
        let Some(pair) = self
            .physics
            .narrow_phase
            .contact_pair(self.tool_collider, wall)
        else {
            return Vector3::zeros();
        };
        let friction: Vector3<f64> = pair
            .solver_manifolds()
            .iter()
            .flat_map(|m| &m.points)
            .map(|point| convert::vector(point.data.warmstart_tangent_world))
            .sum();
        // The normal impulses act on collider2 along +normal; the friction impulses as
        // stored act on collider1.
        let impulse = (convert::vector(pair.total_impulse()) - friction) / dt;
        if pair.collider2 == self.tool_collider {
            impulse
        } else {
            -impulse
        }
    }

    /// Whether the tool body's state is finite.
    pub fn is_finite(&self) -> bool {
        self.physics.bodies.get(self.tool_body).is_some_and(|b| {
            let t = b.translation();
            let v = b.linvel();
            t.x.is_finite()
                && t.y.is_finite()
                && t.z.is_finite()
                && v.x.is_finite()
                && v.y.is_finite()
                && v.z.is_finite()
        })
    }
}

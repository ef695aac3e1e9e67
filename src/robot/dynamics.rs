//! Rigid-body dynamics of the five-joint chain in fixed-size arithmetic: the joint-space
//! mass matrix, the bias torques (Coriolis, centrifugal and gravity) by recursive
//! Newton–Euler, and the joint torques of a force on the last link. Nothing is allocated:
//! every quantity is a 3-vector, a 3×3 or a 5×5 matrix.
//!
//! Frames and units: the base frame (z up), SI units, joint angles in rad with the URDF's
//! zero and signs, as in [`super::ArmModel`].

use nalgebra::{Isometry3, Matrix3, Matrix3x5, Matrix5, Point3, UnitQuaternion, Vector3, Vector5};

use super::chain::{JOINT_COUNT, RevoluteJoint};

/// Mass properties of one link, as a URDF `<inertial>` gives them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkInertia {
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in the link frame, m.
    pub centre: Vector3<f64>,
    /// Inertia tensor about the centre of mass, in link-frame axes, kg·m².
    pub inertia: Matrix3<f64>,
}

impl LinkInertia {
    /// The mass properties of a URDF `<inertial>`: its origin's rotation turns the tensor
    /// into the link frame.
    pub fn from_urdf(inertial: &urdf_rs::Inertial) -> Self {
        let [roll, pitch, yaw] = inertial.origin.rpy.0;
        let rotation = UnitQuaternion::from_euler_angles(roll, pitch, yaw).to_rotation_matrix();
        let i = &inertial.inertia;
        let tensor = Matrix3::new(
            i.ixx, i.ixy, i.ixz, //
            i.ixy, i.iyy, i.iyz, //
            i.ixz, i.iyz, i.izz,
        );
        Self {
            mass: inertial.mass.value,
            centre: Vector3::from(inertial.origin.xyz.0),
            inertia: rotation * tensor * rotation.transpose(),
        }
    }
}

/// The chain's geometry at one configuration, base frame: what every dynamics quantity is
/// built from.
#[derive(Debug, Clone, Copy)]
pub struct ChainPose {
    /// The frame of each joint's child link, base frame.
    pub links: [Isometry3<f64>; JOINT_COUNT],
    /// Each joint's axis, unit, base frame.
    axes: [Vector3<f64>; JOINT_COUNT],
    /// A point of each joint's axis (its joint frame's origin), base frame, m.
    points: [Vector3<f64>; JOINT_COUNT],
    /// Each link's centre of mass, base frame, m.
    centres: [Vector3<f64>; JOINT_COUNT],
    /// Each link's inertia tensor about its centre of mass, base-frame axes, kg·m².
    inertias: [Matrix3<f64>; JOINT_COUNT],
}

impl ChainPose {
    /// Joint torques (N·m) that balance a force `force` (N, base frame) applied at `point`
    /// (base frame, m) of the last link: Jᵀf, column `j` of J being ω_j × (p − p_j).
    pub fn torques_of_force_on_last_link(
        &self,
        point: &Point3<f64>,
        force: &Vector3<f64>,
    ) -> Vector5<f64> {
        Vector5::from_fn(|j, _| {
            self.axes[j]
                .cross(&(point.coords - self.points[j]))
                .dot(force)
        })
    }
}

/// The five moving links of the arm (the children of the revolute joints) with their
/// joints: everything its dynamics needs, read from the same URDF as the kinematics.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainDynamics {
    joints: [RevoluteJoint; JOINT_COUNT],
    links: [LinkInertia; JOINT_COUNT],
}

impl ChainDynamics {
    /// The chain of `joints` (base to wrist roll), link `i` moved by joint `i`.
    pub fn new(joints: [RevoluteJoint; JOINT_COUNT], links: [LinkInertia; JOINT_COUNT]) -> Self {
        Self { joints, links }
    }

    /// The chain of `joints` with each moving link's `<inertial>` read from `robot`; the error
    /// names a child link `robot` does not have.
    pub fn from_urdf(
        robot: &urdf_rs::Robot,
        joints: &[RevoluteJoint; JOINT_COUNT],
    ) -> Result<Self, String> {
        let mut links = [LinkInertia {
            mass: 0.0,
            centre: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }; JOINT_COUNT];
        for (slot, joint) in links.iter_mut().zip(joints) {
            let link = robot
                .links
                .iter()
                .find(|l| l.name == joint.child_link)
                .ok_or_else(|| format!("link `{}` not found", joint.child_link))?;
            *slot = LinkInertia::from_urdf(&link.inertial);
        }
        Ok(Self::new(joints.clone(), links))
    }

    /// The chain's link frames, axes and mass distribution at joint angles `q` (rad).
    pub fn pose(&self, q: &[f64; JOINT_COUNT]) -> ChainPose {
        let mut pose = ChainPose {
            links: [Isometry3::identity(); JOINT_COUNT],
            axes: [Vector3::zeros(); JOINT_COUNT],
            points: [Vector3::zeros(); JOINT_COUNT],
            centres: [Vector3::zeros(); JOINT_COUNT],
            inertias: [Matrix3::zeros(); JOINT_COUNT],
        };
        let mut frame = Isometry3::identity();
        for (i, (joint, link)) in self.joints.iter().zip(&self.links).enumerate() {
            let joint_frame = frame * joint.origin;
            pose.axes[i] = joint_frame.rotation * joint.axis.into_inner();
            pose.points[i] = joint_frame.translation.vector;
            frame = joint_frame * UnitQuaternion::from_axis_angle(&joint.axis, q[i]);
            pose.links[i] = frame;
            pose.centres[i] = (frame * Point3::from(link.centre)).coords;
            let rotation = frame.rotation.to_rotation_matrix();
            pose.inertias[i] = rotation * link.inertia * rotation.transpose();
        }
        pose
    }

    /// The joint-space mass matrix M(q), kg·m²: Σ over the links of Jvᵀ m Jv + Jωᵀ I Jω,
    /// with Jv and Jω the Jacobians of the link's centre of mass and of its rotation.
    pub fn mass_matrix(&self, pose: &ChainPose) -> Matrix5<f64> {
        let mut mass_matrix = Matrix5::zeros();
        for (k, link) in self.links.iter().enumerate() {
            let mut linear = Matrix3x5::zeros();
            let mut angular = Matrix3x5::zeros();
            for j in 0..=k {
                angular.set_column(j, &pose.axes[j]);
                linear.set_column(j, &pose.axes[j].cross(&(pose.centres[k] - pose.points[j])));
            }
            mass_matrix += linear.transpose() * linear * link.mass
                + angular.transpose() * (pose.inertias[k] * angular);
        }
        mass_matrix
    }

    /// Inverse dynamics by recursive Newton–Euler: the joint torques (N·m) that give joint
    /// accelerations `qdd` (rad/s²) at joint rates `qd` (rad/s) under `gravity` (base frame,
    /// m/s²), the base fixed and no other load: M(q)q̈ + C(q, q̇)q̇ + g(q).
    pub fn inverse_dynamics(
        &self,
        pose: &ChainPose,
        qd: &Vector5<f64>,
        qdd: &Vector5<f64>,
        gravity: &Vector3<f64>,
    ) -> Vector5<f64> {
        // Forward: each link's angular velocity and acceleration, and the acceleration of
        // its centre of mass, gravity entering as an upward acceleration of the base.
        let mut omega = Vector3::zeros();
        let mut omega_dot = Vector3::zeros();
        let mut point_acceleration = -gravity;
        let mut previous_point = pose.points[0];
        let mut forces = [Vector3::zeros(); JOINT_COUNT];
        let mut moments = [Vector3::zeros(); JOINT_COUNT];
        for i in 0..JOINT_COUNT {
            // The joint's point is fixed in the previous link.
            let r = pose.points[i] - previous_point;
            point_acceleration += omega_dot.cross(&r) + omega.cross(&omega.cross(&r));
            let spin = pose.axes[i] * qd[i];
            omega_dot += pose.axes[i] * qdd[i] + omega.cross(&spin);
            omega += spin;
            let to_centre = pose.centres[i] - pose.points[i];
            let centre_acceleration = point_acceleration
                + omega_dot.cross(&to_centre)
                + omega.cross(&omega.cross(&to_centre));
            forces[i] = centre_acceleration * self.links[i].mass;
            moments[i] = pose.inertias[i] * omega_dot + omega.cross(&(pose.inertias[i] * omega));
            previous_point = pose.points[i];
        }
        // Backward: the force and the moment (about the joint's point) each joint passes to
        // its link, and its torque about the axis.
        let mut torques = Vector5::zeros();
        let mut force = Vector3::zeros();
        let mut moment = Vector3::zeros();
        let mut next_point = pose.points[JOINT_COUNT - 1];
        for i in (0..JOINT_COUNT).rev() {
            moment += (next_point - pose.points[i]).cross(&force)
                + moments[i]
                + (pose.centres[i] - pose.points[i]).cross(&forces[i]);
            force += forces[i];
            torques[i] = pose.axes[i].dot(&moment);
            next_point = pose.points[i];
        }
        torques
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::UrdfSource;

    fn scorbot() -> ChainDynamics {
        let source = UrdfSource::Bundled;
        let model = source.model().unwrap();
        let robot = urdf_rs::read_from_string(&source.read().unwrap()).unwrap();
        ChainDynamics::from_urdf(&robot, model.joints()).unwrap()
    }

    const Q: [f64; 5] = [0.4, 0.7, -1.1, -0.9, 0.3];
    const QD: [f64; 5] = [0.8, -0.5, 1.2, 0.7, -1.5];

    /// Column j of M is the inverse dynamics of a unit acceleration of joint j at rest without
    /// gravity: the Jacobian sum and Newton–Euler are two independent routes to M.
    #[test]
    fn the_mass_matrix_is_newton_euler_of_unit_accelerations() {
        let dynamics = scorbot();
        let pose = dynamics.pose(&Q);
        let mass_matrix = dynamics.mass_matrix(&pose);
        for j in 0..5 {
            let unit = Vector5::from_fn(|i, _| f64::from(u8::from(i == j)));
            let column =
                dynamics.inverse_dynamics(&pose, &Vector5::zeros(), &unit, &Vector3::zeros());
            assert!(
                (column - mass_matrix.column(j)).amax() < 1e-12,
                "column {j}: {column} against {}",
                mass_matrix.column(j)
            );
        }
        assert!((mass_matrix - mass_matrix.transpose()).amax() < 1e-15);
        assert!(
            mass_matrix.cholesky().is_some(),
            "M must be positive definite"
        );
    }

    /// Gravity's torques are those that hold every link's weight by virtual work:
    /// g_j = −Σ_k m_k γ · (ω_j × (c_k − p_j)).
    #[test]
    fn gravity_torques_are_the_virtual_work_of_the_weights() {
        let dynamics = scorbot();
        let gravity = Vector3::new(0.0, 0.0, -9.81);
        let pose = dynamics.pose(&Q);
        let torques =
            dynamics.inverse_dynamics(&pose, &Vector5::zeros(), &Vector5::zeros(), &gravity);
        for j in 0..5 {
            let held: f64 = (j..5)
                .map(|k| {
                    let weight = gravity * dynamics.links[k].mass;
                    -pose.axes[j]
                        .cross(&(pose.centres[k] - pose.points[j]))
                        .dot(&weight)
                })
                .sum();
            assert!(
                (torques[j] - held).abs() < 1e-12,
                "joint {j}: {} against {held}",
                torques[j]
            );
        }
    }

    /// The velocity terms are the Christoffel symbols of M (from central differences of M):
    /// c_i = Σ_jk (∂M_ij/∂q_k − ½ ∂M_jk/∂q_i) q̇_j q̇_k.
    #[test]
    fn velocity_torques_are_the_christoffel_symbols_of_the_mass_matrix() {
        let dynamics = scorbot();
        let h = 1e-5;
        let derivative = |k: usize| {
            let shifted = |step: f64| {
                let mut q = Q;
                q[k] += step;
                dynamics.mass_matrix(&dynamics.pose(&q))
            };
            (shifted(h) - shifted(-h)) / (2.0 * h)
        };
        let derivatives: Vec<Matrix5<f64>> = (0..5).map(derivative).collect();
        let qd = Vector5::from(QD);
        let expected = Vector5::from_fn(|i, _| {
            let mut sum = 0.0;
            for j in 0..5 {
                for k in 0..5 {
                    sum += (derivatives[k][(i, j)] - 0.5 * derivatives[i][(j, k)]) * qd[j] * qd[k];
                }
            }
            sum
        });
        let pose = dynamics.pose(&Q);
        let torques = dynamics.inverse_dynamics(&pose, &qd, &Vector5::zeros(), &Vector3::zeros());
        assert!(
            (torques - expected).amax() < 1e-8,
            "{torques} against {expected}"
        );
    }

    /// A force on the last link is balanced by Jᵀf: its power at any joint rates equals the
    /// power of the point it acts at, with that point's velocity from a finite difference.
    #[test]
    fn a_force_on_the_last_link_maps_through_the_jacobian_transpose() {
        let dynamics = scorbot();
        let local = Point3::new(0.01, -0.02, 0.15);
        let at = |q: &[f64; 5]| dynamics.pose(q).links[4] * local;
        let pose = dynamics.pose(&Q);
        let force = Vector3::new(1.5, -4.0, 2.5);
        let torques = pose.torques_of_force_on_last_link(&at(&Q), &force);
        let h = 1e-6;
        let mut ahead = Q;
        let mut behind = Q;
        for i in 0..5 {
            ahead[i] += QD[i] * h;
            behind[i] -= QD[i] * h;
        }
        let velocity = (at(&ahead) - at(&behind)) / (2.0 * h);
        let power = torques.dot(&Vector5::from(QD));
        assert!(
            (power - force.dot(&velocity)).abs() < 1e-8,
            "{power} against {}",
            force.dot(&velocity)
        );
    }
}

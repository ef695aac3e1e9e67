//! The fixed-size chain dynamics (`arm = "chain"`) against rapier's multibody of the same
//! URDF (`arm = "multibody"`): the mass matrix, the gravity torques and a free swing.
//!
//! rapier computes in f32, so "equal" here means to f32 precision (relative 1e-5 of the
//! largest entry, with a factor of ten for the solver's summation order); the chain's own f64
//! identities (M by two routes, gravity by virtual work, Coriolis by Christoffel symbols) are
//! tested to 1e-12 in its unit tests.

use std::path::Path;

use nalgebra::{DMatrix, Matrix5, Vector3, Vector5};
use rapier3d::prelude::*;
use scorbot_sim::robot::{ArmModel, ChainDynamics};
use scorbot_sim::world::{Physics, UrdfMultibody, fuse_fixed_child, rig_parameters};

const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/scorbot_er7.urdf");
const GRAVITY: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);
const DT: f64 = 1e-3;
/// rapier's default damping of a multibody's angular joint, N·m·s/rad, implicit: it adds
/// dt·d to the mass matrix's diagonal (`MultibodyJoint::default_damping`, rapier 0.36).
const JOINT_DAMPING: f64 = 0.1;
/// A configuration away from every symmetry: the shoulder raised, the elbow and the wrist bent.
const Q0: [f64; 5] = [0.4, 0.7, -1.1, -0.9, 0.3];

/// The URDF with the sensor and the tool bolted to the flange (as one rigid arm), no
/// collision shapes.
fn rigid_arm() -> rapier3d_urdf::urdf_rs::Robot {
    let mut robot = rapier3d_urdf::urdf_rs::read_file(URDF).unwrap();
    for link in &mut robot.links {
        link.collision.clear();
    }
    for joint in ["tool_mount", "ft_sensor_mount"] {
        fuse_fixed_child(&mut robot, joint).unwrap();
    }
    robot
}

fn chain(robot: &rapier3d_urdf::urdf_rs::Robot) -> ChainDynamics {
    let model = ArmModel::from_urdf_file(URDF).unwrap();
    ChainDynamics::from_urdf(robot, model.joints()).unwrap()
}

/// rapier's multibody of `robot`, unservoed, at `q`, at rest.
struct Multibody {
    physics: Physics,
    handle: MultibodyIndex,
    /// The multibody's link of each revolute joint, base … roll.
    links: [usize; 5],
}

impl Multibody {
    fn at(robot: &rapier3d_urdf::urdf_rs::Robot, q: &[f64; 5]) -> Self {
        let model = ArmModel::from_urdf_file(URDF).unwrap();
        let loaded = UrdfMultibody::load(robot, Path::new("."));
        let bodies_of_joints = model
            .joints()
            .clone()
            .map(|joint| loaded.link(&joint.child_link).unwrap().body);
        let UrdfMultibody {
            mut bodies,
            colliders,
            multibody_joints: mut joints,
            ..
        } = loaded;
        let link_of = |body: RigidBodyHandle| *joints.rigid_body_link(body).unwrap();
        let handle = link_of(bodies_of_joints[0]).multibody;
        let links = bodies_of_joints.map(|body| link_of(body).id);
        let multibody = joints.get_multibody_mut(handle).unwrap();
        let dofs = links.map(|id| multibody.link(id).unwrap().assembly_id());
        let mut displacement = vec![0.0; multibody.ndofs()];
        for (dof, angle) in dofs.iter().zip(q) {
            displacement[*dof] = *angle as Real;
        }
        multibody.apply_displacements(&displacement);
        multibody.forward_kinematics(&bodies, true);
        multibody.update_rigid_bodies(&mut bodies, true);
        let parameters = rig_parameters(DT, 1, 1);
        Self {
            physics: Physics::new(parameters, bodies, colliders, joints),
            handle,
            links,
        }
    }

    fn multibody(&self) -> &rapier3d::dynamics::Multibody {
        self.physics
            .multibody_joints
            .get_multibody(self.handle)
            .unwrap()
    }

    fn angles(&self) -> Vector5<f64> {
        let multibody = self.multibody();
        // A revolute joint's angle is the coordinate of its free angular axis (x: slot 3).
        Vector5::from_fn(|i, _| {
            multibody
                .link(self.links[i])
                .map_or(f64::NAN, |link| f64::from(link.joint().coords()[3]))
        })
    }

    /// Each joint's degree of freedom in the multibody's generalized coordinates, as the
    /// multibody numbers them now (it renumbers them once its root is fixed, at the first
    /// step).
    fn dofs(&self) -> [usize; 5] {
        let multibody = self.multibody();
        self.links.map(|id| {
            multibody
                .link(id)
                .map_or(usize::MAX, |link| link.assembly_id())
        })
    }

    fn rates(&self) -> Vector5<f64> {
        let dofs = self.dofs();
        let v = self.multibody().generalized_velocity();
        Vector5::from_fn(|i, _| f64::from(v[dofs[i]]))
    }

    /// M⁻¹ as rapier factorised it for the last step, in joint order.
    fn inverse_mass(&self) -> Matrix5<f64> {
        let multibody = self.multibody();
        let n = multibody.ndofs();
        let mut identity = DMatrix::<Real>::identity(n, n);
        multibody.inv_augmented_mass().solve_mut(&mut identity);
        let dofs = self.dofs();
        Matrix5::from_fn(|i, j| f64::from(identity[(dofs[i], dofs[j])]))
    }
}

fn close(actual: &Matrix5<f64>, expected: &Matrix5<f64>, what: &str) {
    let scale = expected.amax();
    assert!(
        (actual - expected).amax() <= 1e-4 * scale,
        "{what}: {actual} against {expected}"
    );
}

/// One step from rest under gravity: rapier's (M + dt·d)⁻¹ and its joint rates
/// dt·(M + dt·d)⁻¹(−g(q)) are the chain's to f32 precision.
#[test]
fn mass_matrix_and_gravity_torques_match_rapier() {
    let robot = rigid_arm();
    let dynamics = chain(&robot);
    let mut multibody = Multibody::at(&robot, &Q0);
    assert!((multibody.angles() - Vector5::from(Q0)).amax() < 1e-6);
    multibody.physics.step();

    let pose = dynamics.pose(&Q0);
    let mass = dynamics.mass_matrix(&pose) + Matrix5::identity() * (DT * JOINT_DAMPING);
    let inverse = mass.try_inverse().unwrap();
    close(&multibody.inverse_mass(), &inverse, "(M + dt·d)⁻¹");

    let gravity_torques =
        dynamics.inverse_dynamics(&pose, &Vector5::zeros(), &Vector5::zeros(), &GRAVITY);
    let expected = -inverse * gravity_torques * DT;
    let rates = multibody.rates();
    assert!(
        (rates - expected).amax() <= 1e-4 * expected.amax(),
        "rates after one step: {rates} against {expected}"
    );
}

/// A tenth of a second of free swing under gravity from `Q0`, no servos, the joints' default
/// damping implicit: the chain integrated as rapier integrates (semi-implicit Euler, 1 ms)
/// follows rapier's multibody. The two differ in
/// how the velocity terms enter the step (rapier treats them semi-implicitly), an O(dt)
/// difference: it is held to the chain's own O(dt) error, its 1 ms swing against its 0.1 ms
/// swing.
#[test]
fn a_free_swing_follows_rapier() {
    let robot = rigid_arm();
    let dynamics = chain(&robot);
    let swing = |dt: f64, steps: usize| {
        let mut q = Q0;
        let mut qd = Vector5::zeros();
        for _ in 0..steps {
            let pose = dynamics.pose(&q);
            let mass = dynamics.mass_matrix(&pose) + Matrix5::identity() * (dt * JOINT_DAMPING);
            let bias = dynamics.inverse_dynamics(&pose, &qd, &Vector5::zeros(), &GRAVITY)
                + qd * JOINT_DAMPING;
            qd -= mass.cholesky().unwrap().solve(&bias) * dt;
            for i in 0..5 {
                q[i] += qd[i] * dt;
            }
        }
        Vector5::from(q)
    };
    // Short enough to stay clear of the joint limits, which rapier enforces and the chain
    // does not model.
    let coarse = swing(DT, 100);
    let fine = swing(DT / 10.0, 1000);
    let mut multibody = Multibody::at(&robot, &Q0);
    for _ in 0..100 {
        multibody.physics.step();
    }
    let rapier = multibody.angles();
    let moved = (coarse - Vector5::from(Q0)).amax();
    assert!(moved > 0.02, "the arm must swing: {moved} rad");
    let own_error = (coarse - fine).amax();
    let difference = (rapier - coarse).amax();
    assert!(
        difference <= own_error.max(1e-5),
        "rapier {rapier} against the chain {coarse}: {difference} rad apart, the chain's own \
         1 ms error {own_error} rad"
    );
}

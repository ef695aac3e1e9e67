//! Cost of the rapier world.
//!
//! - `world/fig08_first_5_s_closed_loop`: the first 5 s of `paper_fig8` (approach, first
//!   contact, tracking along the bottom wall) with the realistic sensor, 5000 physics steps
//!   at 1 ms with the scenario's solver settings. Divide by 5000 for the cost of one physics
//!   step, and 5 s by it for the real-time factor.
//! - `rapier_floor/arm_alone_1000_steps`: rapier by itself: the URDF with the sensor and
//!   the tool fused onto the flange (six multibody links, as the world has, the probe rigid),
//!   loaded by rapier3d-urdf into a fixed-base multibody, five joint motors holding the arm
//!   still, 1000 steps at 1 ms with one substep and one solver iteration, no collision
//!   shapes, no CCD, no sensor, no controller. The least a step of this arm can cost in rapier, whatever the
//!   world around it does.
//!
//! `cargo bench --bench world_step`.

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};
use scorbot_sim::scenario::Scenario;
use scorbot_sim::world::{Physics, World, WorldConfig, fuse_fixed_child};

fn urdf_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scorbot_er7.urdf")
}

fn closed_loop(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/fig08_path.toml");
    let scenario = Scenario::load(&path).unwrap();
    let config = WorldConfig {
        ..scenario.world_config()
    };
    let start = scenario.tool_start_t();
    let mut group = c.benchmark_group("world");
    group.sample_size(10);
    group.bench_function("fig08_first_5_s_closed_loop", |b| {
        b.iter_batched(
            || {
                let world = World::new(config.clone(), &scenario.workpiece, start).unwrap();
                (world, scenario.controller.clone())
            },
            |(mut world, mut controller)| {
                black_box(scorbot_sim::runner::run(
                    &mut controller,
                    &mut world,
                    5.0,
                    |_, _| {},
                ))
            },
            criterion::BatchSize::LargeInput,
        )
    });
    group.finish();
}

/// The bare rapier multibody of the URDF, its revolute joints servoed to hold zero.
struct BareArm {
    physics: Physics,
}

impl BareArm {
    fn load() -> Self {
        let mut robot = rapier3d_urdf::urdf_rs::read_file(urdf_path()).unwrap();
        for link in &mut robot.links {
            link.collision.clear();
        }
        for joint in ["tool_mount", "ft_sensor_mount"] {
            fuse_fixed_child(&mut robot, joint).unwrap();
        }
        let options = UrdfLoaderOptions {
            make_roots_fixed: true,
            ..UrdfLoaderOptions::default()
        };
        let urdf_robot = UrdfRobot::from_robot(&robot, options, Path::new("."));
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut multibody_joints = MultibodyJointSet::new();
        let handles = urdf_robot.insert_using_multibody_joints(
            &mut bodies,
            &mut colliders,
            &mut multibody_joints,
            UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
        );
        for link in &handles.links {
            if let Some(body) = bodies.get_mut(link.body) {
                *body.activation_mut() = RigidBodyActivation::cannot_sleep();
            }
        }
        let root = handles.links[0].body;
        let multibody = multibody_joints
            .rigid_body_link(root)
            .map(|link| link.multibody)
            .unwrap();
        let multibody = multibody_joints.get_multibody_mut(multibody).unwrap();
        for link in multibody.links_mut() {
            if link.joint().ndofs() == 1 {
                link.joint
                    .data
                    .set_motor(JointAxis::AngX, 0.0, 0.0, 1.0e5, 1.0e3)
                    .set_motor_model(JointAxis::AngX, MotorModel::ForceBased);
            }
        }
        let parameters = IntegrationParameters {
            dt: 1.0e-3,
            num_solver_iterations: 1,
            num_internal_pgs_iterations: 1,
            max_ccd_substeps: 0,
            ..IntegrationParameters::default()
        };
        Self {
            physics: Physics::new(parameters, bodies, colliders, multibody_joints),
        }
    }
}

fn rapier_floor(c: &mut Criterion) {
    let mut group = c.benchmark_group("rapier_floor");
    group.sample_size(20);
    group.bench_function("arm_alone_1000_steps", |b| {
        b.iter_batched(
            BareArm::load,
            |mut arm| {
                for _ in 0..1000 {
                    arm.physics.step();
                }
                black_box(arm.physics.bodies.len())
            },
            criterion::BatchSize::LargeInput,
        )
    });
    group.finish();
}

criterion_group!(benches, closed_loop, rapier_floor);
criterion_main!(benches);

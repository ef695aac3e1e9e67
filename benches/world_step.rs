//! Cost of the rapier world.
//!
//! - `world/fig08_closed_loop_recorded/{chain,multibody}`: the whole of `fig08_path` (the
//!   approach, the loop round corners A–E, 38.8 s, about 38 800 physics steps at 1 ms) as
//!   `run` replays it: realistic sensor, controller, inverse kinematics, and the rerun
//!   recording written to a file; on each arm plant. The summary divides by the physics steps.
//! - `world/fig08_closed_loop_recorded/chain_real_arm`: the same on the chain plant with
//!   every effect of the real arm on (`scenarios/fig08_real_arm.toml`: latency, tuned servos
//!   on motors with inertia, encoder counts, D/A steps, backlash and joint give); it runs
//!   longer (the paper's law limit-cycles on that arm), so the summary compares µs per step.
//! - `rapier_floor/arm_alone_1000_steps`: rapier by itself: the URDF with the sensor and
//!   the tool fused onto the flange (six multibody links, as the world has, the probe rigid),
//!   loaded by rapier3d-urdf into a fixed-base multibody, five joint motors holding the arm
//!   still, 1000 steps at 1 ms with one substep and one solver iteration, no collision
//!   shapes, no CCD, no sensor, no controller. The least a step of this arm can cost in rapier, whatever the
//!   world around it does.
//! - `rapier_floor/contact_only_1000_steps/<wall>`: rapier's contact world without the arm:
//!   the probe (the URDF tool's sphere and mass) on the rig's flexure (5 kN/m) under a
//!   kinematic sensor body that slides it along `paper_fig8`'s bottom wall at 10 mm/s,
//!   pressed 1.08 mm in (5.4 N), with μ = 0.3 and the chain plant's solver settings (one
//!   substep, four iterations). The probe is held as the chain plant holds it: a ball whose
//!   rotations are locked on the body, the flexure's three springs a joint from the sensor
//!   body to its centre. The least a step costs with the contact kept in rapier and the arm's
//!   dynamics anywhere else; the wall built as the rig builds it (`compound`) and four other
//!   ways ([`WallShape`]), to measure what the narrow phase against it costs.
//! - Last, a summary: the two closed loops and the contact-only floors timed in turn, nine
//!   rounds, printed as the median µs per physics step (with the spread), each floor's
//!   contact force, and the ratios.
//!
//! `cargo bench --bench world_step`.

use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use rapier3d::prelude::*;
use scorbot_sim::replay::{self, LawRun};
use scorbot_sim::scenario::Scenario;
use scorbot_sim::trace::{Recorder, RecordingTarget};
use scorbot_sim::world::{
    ArmPlant, CollisionSlot, Physics, UrdfMultibody, WorldBatch, flexure_springs, fuse_fixed_child,
    rig_parameters,
};

fn urdf_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scorbot_er7.urdf")
}

/// The scenario of the real arm's closed loop.
const REAL_ARM: &str = "fig08_real_arm";

/// Steps of each floor benchmark.
const FLOOR_STEPS: usize = 1000;

/// `fig08_path` on `arm`, replayed as `run` replays it, its recording written into `dir`;
/// returns the physics steps taken.
fn recorded_fig08(arm: ArmPlant, dir: &Path) -> u64 {
    recorded("fig08_path", arm, dir)
}

/// The scenario `name` on `arm`, replayed as `run` replays it, its recording written into
/// `dir`; returns the physics steps taken.
fn recorded(name: &str, arm: ArmPlant, dir: &Path) -> u64 {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenarios/{name}.toml"));
    let mut scenario = Scenario::load(&path).unwrap();
    scenario.spec.plant.arm = arm;
    let target = RecordingTarget::File(dir.join(format!("{name}_{}.rrd", arm.key())));
    let mut recorder = Recorder::new(&scenario, target).unwrap();
    let runs = replay::replay(&scenario, &mut recorder).unwrap();
    recorder.finish(&runs).unwrap();
    runs.iter().map(LawRun::physics_steps).sum()
}

fn closed_loop(c: &mut Criterion) {
    let dir = recordings_dir();
    let mut group = c.benchmark_group("world/fig08_closed_loop_recorded");
    group.sample_size(10);
    for arm in [ArmPlant::Chain, ArmPlant::Multibody] {
        group.bench_function(arm.key(), |b| {
            b.iter(|| black_box(recorded_fig08(arm, &dir)))
        });
    }
    group.bench_function("chain_real_arm", |b| {
        b.iter(|| black_box(recorded(REAL_ARM, ArmPlant::Chain, &dir)))
    });
    group.finish();
}

/// A fresh folder for the benchmark's recordings, under the target directory.
fn recordings_dir() -> std::path::PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench-recordings");
    std::fs::create_dir_all(&dir).unwrap();
    dir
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
        let loaded = UrdfMultibody::load(&robot, Path::new("."));
        let mut multibody_joints = loaded.multibody_joints;
        let root = loaded.links[0].1.body;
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
            physics: Physics::new(
                parameters,
                loaded.bodies,
                loaded.colliders,
                multibody_joints,
            ),
        }
    }
}

/// How the contact-only floor builds the Fig. 8 wall.
#[derive(Debug, Clone, Copy)]
enum WallShape {
    /// As the rig does: one collider, the compound of the wall's parts.
    Compound,
    /// One collider per part of the compound.
    Split,
    /// Only the part the probe slides on.
    Nearest,
    /// The contour as a polyline (arcs in chords of [`POLYLINE_CHORD_M`]) at the probe
    /// centre's height.
    Polyline,
    /// The wall's faces as a triangle mesh (the polyline's chords, floor to top), its
    /// internal edges fixed.
    Trimesh,
}

/// Longest chord of the polyline and triangle-mesh walls, m.
const POLYLINE_CHORD_M: f64 = 0.5e-3;

impl WallShape {
    const ALL: [Self; 5] = [
        Self::Compound,
        Self::Split,
        Self::Nearest,
        Self::Polyline,
        Self::Trimesh,
    ];

    fn name(self) -> &'static str {
        match self {
            Self::Compound => "compound",
            Self::Split => "split",
            Self::Nearest => "nearest",
            Self::Polyline => "polyline",
            Self::Trimesh => "trimesh",
        }
    }
}

/// The probe on its flexure, driven by a kinematic sensor body, against the Fig. 8 wall; or
/// several such copies in one rapier world, all in the same place, each probe touching only
/// its own wall (collision groups), to measure what rapier's step costs per copy when it
/// steps several rigs at once.
struct ContactOnly {
    physics: Physics,
    /// Each copy's sensor body.
    sensors: Vec<RigidBodyHandle>,
    /// Each copy's probe.
    probes: Vec<RigidBodyHandle>,
    /// Where the sensor bodies start, task frame, m.
    start: Vector,
}

impl ContactOnly {
    /// Feed along the wall, m/s.
    const FEED_M_S: f64 = 0.01;
    /// How far the sensor body sits inside the probe's contact, m: F/k at the set point.
    const PRESS_M: f64 = 0.55 * 9.806_65 / 5000.0;
    /// The most copies one world holds: a probe and its wall take a collision group each of
    /// rapier's 32.
    const MAX_COPIES: usize = CollisionSlot::COUNT;

    /// `copies` rigs (1 to [`Self::MAX_COPIES`]) with the wall built as `wall`.
    fn load(wall: WallShape, copies: usize) -> Self {
        assert!((1..=Self::MAX_COPIES).contains(&copies));
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/fig08_friction.toml");
        let scenario = Scenario::load(&path).unwrap();
        let config = scenario.world_config();
        let robot = rapier3d_urdf::urdf_rs::read_file(urdf_path()).unwrap();
        let mass = robot
            .links
            .iter()
            .find(|link| link.name == "tool")
            .map(|link| link.inertial.mass.value)
            .unwrap();
        let radius = config.tool_radius_m;
        let height = scenario.tool_start_t().z;
        // The bottom wall is y = 0 with the pocket above it: the probe touches it at y = r.
        let start = Vector::new(0.06, (radius - Self::PRESS_M) as Real, height as Real);
        let compound = scenario.workpiece.wall_collider_shape().unwrap();
        let parts: Vec<(Pose, SharedShape)> = match wall {
            WallShape::Compound => vec![(Pose::IDENTITY, compound)],
            WallShape::Split => compound.as_compound().unwrap().shapes().to_vec(),
            WallShape::Polyline => {
                let points = scenario.workpiece.contour().polyline(POLYLINE_CHORD_M);
                let at = |p: &nalgebra::Point2<f64>| {
                    Vector::new(p.x as Real, p.y as Real, height as Real)
                };
                vec![(
                    Pose::IDENTITY,
                    SharedShape::polyline(points.iter().map(at).collect(), None),
                )]
            }
            WallShape::Trimesh => {
                let points = scenario.workpiece.contour().polyline(POLYLINE_CHORD_M);
                let wall_top = scenario.workpiece.wall_height();
                let vertices: Vec<Vector> = points
                    .iter()
                    .flat_map(|p| {
                        [0.0, wall_top].map(|z| Vector::new(p.x as Real, p.y as Real, z as Real))
                    })
                    .collect();
                let indices: Vec<[u32; 3]> = (0..points.len() as u32 - 1)
                    .flat_map(|i| {
                        let (a, b) = (2 * i, 2 * i + 2);
                        [[a, b, a + 1], [a + 1, b, b + 1]]
                    })
                    .collect();
                let mesh = SharedShape::trimesh_with_flags(
                    vertices,
                    indices,
                    TriMeshFlags::FIX_INTERNAL_EDGES_TWO_SIDED,
                )
                .unwrap();
                vec![(Pose::IDENTITY, mesh)]
            }
            WallShape::Nearest => {
                let parts = compound.as_compound().unwrap().shapes();
                let probe_at = start + Vector::new(0.0, Self::PRESS_M as Real, 0.0);
                let nearest = parts
                    .iter()
                    .min_by(|a, b| {
                        let d = |(pose, shape): &(Pose, SharedShape)| {
                            shape.distance_to_point(pose, probe_at, true)
                        };
                        d(a).total_cmp(&d(b))
                    })
                    .unwrap();
                vec![nearest.clone()]
            }
        };
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let (mut sensors, mut probes) = (Vec::new(), Vec::new());
        for copy in 0..copies {
            let slot = CollisionSlot::new(copy).expect("at most MAX_COPIES copies");
            let sensor = bodies.insert(
                RigidBodyBuilder::kinematic_position_based()
                    .translation(start)
                    .build(),
            );
            let probe = bodies.insert(
                RigidBodyBuilder::dynamic()
                    .translation(start + Vector::new(0.0, Self::PRESS_M as Real, 0.0))
                    .lock_rotations()
                    .can_sleep(false)
                    .build(),
            );
            let probe_collider = ColliderBuilder::ball(radius as Real)
                .mass(mass as Real)
                .friction(config.friction as Real)
                .friction_combine_rule(CoefficientCombineRule::Min)
                .collision_groups(slot.probe_groups())
                .build();
            colliders.insert_with_parent(probe_collider, probe, &mut bodies);
            for (pose, shape) in &parts {
                let wall = ColliderBuilder::new(shape.clone())
                    .position(*pose)
                    .friction(config.friction as Real)
                    .friction_combine_rule(CoefficientCombineRule::Min)
                    .collision_groups(slot.wall_groups())
                    .build();
                colliders.insert(wall);
            }
            sensors.push(sensor);
            probes.push(probe);
        }
        let parameters = rig_parameters(
            config.physics_step_s,
            config.solver_substeps,
            config.solver_iterations,
        );
        let mut physics = Physics::new(parameters, bodies, colliders, MultibodyJointSet::new());
        let k = config.flexure_stiffness_n_per_m;
        let damping = 2.0 * config.flexure_damping_ratio * (k * mass).sqrt();
        for (sensor, probe) in sensors.iter().zip(&probes) {
            let joint = flexure_springs(k, damping, Pose::IDENTITY);
            physics.impulse_joints.insert(*sensor, *probe, joint, true);
        }
        Self {
            physics,
            sensors,
            probes,
            start,
        }
    }

    /// Each copy's probe as simulated: the bits of its position and velocity.
    fn probe_states(&self) -> Vec<[u32; 6]> {
        self.probes
            .iter()
            .filter_map(|probe| self.physics.bodies.get(*probe))
            .map(|body| {
                let (p, v) = (body.translation(), body.linvel());
                [p.x, p.y, p.z, v.x, v.y, v.z].map(f32::to_bits)
            })
            .collect()
    }

    /// The force the walls exerted on the probes over the last step, per copy, N: the
    /// contact pairs' impulses over the step, normal and friction.
    fn contact_force_n(&self) -> f64 {
        let dt = self.physics.parameters.dt;
        let impulse: Vector = self
            .physics
            .narrow_phase
            .contact_pairs()
            .map(|pair| pair.total_impulse())
            .sum();
        f64::from((impulse / dt).length()) / self.sensors.len() as f64
    }

    /// Moves the sensor body on along the wall and steps.
    fn step(&mut self, index: usize) {
        let dt = f64::from(self.physics.parameters.dt);
        let along = (Self::FEED_M_S * dt * (index + 1) as f64) as Real;
        for sensor in &self.sensors {
            if let Some(body) = self.physics.bodies.get_mut(*sensor) {
                body.set_next_kinematic_translation(self.start + Vector::new(along, 0.0, 0.0));
            }
        }
        self.physics.step();
    }
}

fn rapier_floor(c: &mut Criterion) {
    let mut group = c.benchmark_group("rapier_floor");
    group.sample_size(20);
    group.bench_function("arm_alone_1000_steps", |b| {
        b.iter_batched(
            BareArm::load,
            |mut arm| {
                for _ in 0..FLOOR_STEPS {
                    arm.physics.step();
                }
                black_box(arm.physics.bodies.len())
            },
            criterion::BatchSize::LargeInput,
        )
    });
    for wall in WallShape::ALL {
        group.bench_function(format!("contact_only_1000_steps/{}", wall.name()), |b| {
            b.iter_batched(
                || ContactOnly::load(wall, 1),
                |mut world| {
                    for i in 0..FLOOR_STEPS {
                        world.step(i);
                    }
                    black_box(world.physics.narrow_phase.contact_pairs().count())
                },
                criterion::BatchSize::LargeInput,
            )
        });
    }
    group.finish();
}

/// µs per step of one timed call of `work` on what `setup` built; `work` returns the steps.
fn time_per_step<T>(setup: impl Fn() -> T, work: impl Fn(T) -> u64) -> f64 {
    let input = setup();
    let started = Instant::now();
    let steps = black_box(work(input));
    started.elapsed().as_secs_f64() * 1e6 / steps as f64
}

fn median_and_spread(mut values: Vec<f64>) -> (f64, f64, f64) {
    values.sort_by(f64::total_cmp);
    (
        values[values.len() / 2],
        values[0],
        values[values.len() - 1],
    )
}

/// The contact floors the summary times: each wall of [`WallShape::ALL`] alone, then the
/// compound wall's rig in several copies stepped as one rapier world: as many as a sweep puts
/// in one ([`WorldBatch::CAPACITY`]), and as many as the collision groups allow.
fn summary_floors() -> Vec<(WallShape, usize)> {
    WallShape::ALL
        .into_iter()
        .map(|wall| (wall, 1))
        .chain([
            (WallShape::Compound, WorldBatch::CAPACITY),
            (WallShape::Compound, ContactOnly::MAX_COPIES),
        ])
        .collect()
}

/// `copies` rigs stepped `FLOOR_STEPS` times.
fn floor_run(wall: WallShape, copies: usize) -> ContactOnly {
    let mut world = ContactOnly::load(wall, copies);
    for i in 0..FLOOR_STEPS {
        world.step(i);
    }
    world
}

/// The closed loops on both plants and the contact-only floors ([`summary_floors`]), timed in
/// turn round by round so that the machine's drift falls on all alike; prints medians (a
/// floor's per copy), each floor's contact force, whether every copy of a several-copy world
/// ended bit for bit as the rig alone, and the ratios.
fn summary(_: &mut Criterion) {
    const ROUNDS: usize = 9;
    let dir = recordings_dir();
    let (mut chain, mut multibody, mut real_arm) = (Vec::new(), Vec::new(), Vec::new());
    let floor_rigs = summary_floors();
    let mut floors: Vec<Vec<f64>> = vec![Vec::new(); floor_rigs.len()];
    for _ in 0..ROUNDS {
        chain.push(time_per_step(
            || (),
            |()| recorded_fig08(ArmPlant::Chain, &dir),
        ));
        multibody.push(time_per_step(
            || (),
            |()| recorded_fig08(ArmPlant::Multibody, &dir),
        ));
        real_arm.push(time_per_step(
            || (),
            |()| recorded(REAL_ARM, ArmPlant::Chain, &dir),
        ));
        for ((wall, copies), floor) in floor_rigs.iter().copied().zip(&mut floors) {
            floor.push(time_per_step(
                || ContactOnly::load(wall, copies),
                |mut world| {
                    for i in 0..FLOOR_STEPS {
                        world.step(i);
                    }
                    (FLOOR_STEPS * copies) as u64
                },
            ));
        }
    }
    let (chain, multibody, real_arm) = (
        median_and_spread(chain),
        median_and_spread(multibody),
        median_and_spread(real_arm),
    );
    let floors: Vec<_> = floors.into_iter().map(median_and_spread).collect();
    let line = |name: &str, (median, low, high): (f64, f64, f64)| {
        println!(
            "  {name:<64} {median:>6.2} µs per step ({low:.2}–{high:.2}), {:>5.0}× real time",
            1e3 / median
        );
    };
    println!("summary: median of {ROUNDS} rounds, µs per 1 ms physics step (min–max)");
    line("fig08 recorded closed loop, arm = \"multibody\"", multibody);
    line("fig08 recorded closed loop, arm = \"chain\"", chain);
    line(
        "fig08 recorded closed loop, chain, the real arm (fig08_real_arm)",
        real_arm,
    );
    let alone = floor_run(WallShape::Compound, 1).probe_states()[0];
    for ((wall, copies), floor) in floor_rigs.iter().copied().zip(&floors) {
        let world = floor_run(wall, copies);
        let name = if copies == 1 {
            format!("rapier contact-only floor, wall {}", wall.name())
        } else {
            let as_alone = world.probe_states().iter().all(|state| *state == alone);
            format!(
                "  … {copies} copies in one world, per copy{}",
                if as_alone {
                    ", each as alone"
                } else {
                    ", NOT as alone"
                }
            )
        };
        line(
            &format!("{name} ({:.2} N)", world.contact_force_n()),
            *floor,
        );
    }
    println!(
        "  multibody / chain {:.2}×, real arm / chain {:.3}×, chain / contact floor (compound wall) {:.2}×",
        multibody.0 / chain.0,
        real_arm.0 / chain.0,
        chain.0 / floors[0].0
    );
}

criterion_group!(benches, closed_loop, rapier_floor, summary);
criterion_main!(benches);

//! The rapier state a world steps, and the step itself: one piece for the rig and for the
//! benchmark that measures rapier alone.

use std::path::Path;

use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLinkHandle, UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot, urdf_rs};

/// Natural frequency of rapier's contact softness (ζ = 1), Hz. The probe settles into the
/// wall until this soft constraint balances the load: at 600 Hz that was 17.5 µm at 5.4 N,
/// a bias in the compensated path; at 2400 Hz it is about 1 µm, with the force no noisier
/// (fig07: 1200–3600 Hz all give 0.052 ± 0.001 N RMS; 6000 Hz adds solver jitter, 0.065 N).
const CONTACT_SOFTNESS_HZ: Real = 2400.0;

/// Gravity along the base frame's z (up), m/s².
pub const GRAVITY_Z_M_S2: f64 = -9.81;

/// Gravity, base frame, as rapier takes it.
const GRAVITY: Vector = Vector::new(0.0, 0.0, GRAVITY_Z_M_S2 as Real);

/// Every rapier set and pipeline stage of one world.
pub struct Physics {
    /// Step length, solver substeps and iterations, contact settings.
    pub parameters: IntegrationParameters,
    /// The bodies.
    pub bodies: RigidBodySet,
    /// The colliders.
    pub colliders: ColliderSet,
    /// Joints between free bodies (the sensor flexure).
    pub impulse_joints: ImpulseJointSet,
    /// Reduced-coordinate joints (the arm).
    pub multibody_joints: MultibodyJointSet,
    /// Contact pairs and their manifolds.
    pub narrow_phase: NarrowPhase,
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad_phase: DefaultBroadPhase,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
}

impl Physics {
    /// A world of these bodies, colliders and multibody joints, without impulse joints yet.
    pub fn new(
        parameters: IntegrationParameters,
        bodies: RigidBodySet,
        colliders: ColliderSet,
        multibody_joints: MultibodyJointSet,
    ) -> Self {
        Self {
            parameters,
            bodies,
            colliders,
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints,
            narrow_phase: NarrowPhase::new(),
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad_phase: DefaultBroadPhase::new(),
            soft_bodies: SoftBodySet::new(),
            ccd: CCDSolver::new(),
        }
    }

    /// A world of these integration parameters with nothing in it yet.
    pub fn empty(parameters: IntegrationParameters) -> Self {
        Self::new(
            parameters,
            RigidBodySet::new(),
            ColliderSet::new(),
            MultibodyJointSet::new(),
        )
    }

    /// Removes `body` with its colliders and the joints attached to it.
    pub fn remove_body(&mut self, body: RigidBodyHandle) {
        self.bodies.remove(
            body,
            &mut self.islands,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            true,
        );
    }

    /// Removes `collider`, one attached to no body (a fixed wall).
    pub fn remove_collider(&mut self, collider: ColliderHandle) {
        self.colliders.remove(
            collider,
            &mut self.islands,
            &mut self.bodies,
            &mut self.soft_bodies,
            false,
        );
    }

    /// One step of `parameters.dt` under gravity.
    pub fn step(&mut self) {
        self.pipeline.step(
            GRAVITY,
            &self.parameters,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd,
            &(),
            &(),
        );
    }
}

/// A URDF loaded by rapier3d-urdf into a multibody with its roots fixed, no self-contacts,
/// and every link kept awake (a servoed arm never sleeps: a sleeping island would ignore new
/// motor targets). The plant, the floor benchmark and the dynamics tests load the arm alike.
pub struct UrdfMultibody {
    /// The links' bodies.
    pub bodies: RigidBodySet,
    /// Their colliders (only what the URDF still has).
    pub colliders: ColliderSet,
    /// The multibody joints.
    pub multibody_joints: MultibodyJointSet,
    /// Every loaded link, by URDF name, with its handles, in loading order.
    pub links: Vec<(String, UrdfLinkHandle)>,
}

impl UrdfMultibody {
    /// Loads `robot`, its meshes relative to `mesh_dir`, into sets of its own.
    pub fn load(robot: &urdf_rs::Robot, mesh_dir: &Path) -> Self {
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut multibody_joints = MultibodyJointSet::new();
        let links = Self::insert(
            robot,
            mesh_dir,
            &mut bodies,
            &mut colliders,
            &mut multibody_joints,
        );
        Self {
            bodies,
            colliders,
            multibody_joints,
            links,
        }
    }

    /// Loads `robot`, its meshes relative to `mesh_dir`, into the given sets; returns every
    /// loaded link, by URDF name, with its handles, in loading order.
    pub fn insert(
        robot: &urdf_rs::Robot,
        mesh_dir: &Path,
        bodies: &mut RigidBodySet,
        colliders: &mut ColliderSet,
        multibody_joints: &mut MultibodyJointSet,
    ) -> Vec<(String, UrdfLinkHandle)> {
        let options = UrdfLoaderOptions {
            make_roots_fixed: true,
            ..UrdfLoaderOptions::default()
        };
        let urdf_robot = UrdfRobot::from_robot(robot, options, mesh_dir);
        let names: Vec<String> = urdf_robot
            .links
            .iter()
            .map(|l| robot.links[l.urdf_link_index].name.clone())
            .collect();
        let handles = urdf_robot.insert_using_multibody_joints(
            bodies,
            colliders,
            multibody_joints,
            UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
        );
        for link in &handles.links {
            if let Some(body) = bodies.get_mut(link.body) {
                *body.activation_mut() = RigidBodyActivation::cannot_sleep();
            }
        }
        names.into_iter().zip(handles.links).collect()
    }

    /// The handles of the loaded link `name` among `links`, as [`Self::insert`] returns them.
    pub fn link_in<'a>(
        links: &'a [(String, UrdfLinkHandle)],
        name: &str,
    ) -> Option<&'a UrdfLinkHandle> {
        links
            .iter()
            .find(|(link, _)| link == name)
            .map(|(_, handles)| handles)
    }

    /// The handles of the loaded link `name`.
    pub fn link(&self, name: &str) -> Option<&UrdfLinkHandle> {
        Self::link_in(&self.links, name)
    }
}

/// The rig's integration parameters: steps of `step_s` seconds, `substeps` solver substeps of
/// `iterations` constraint iterations each, the contact stiff and unclustered, Coulomb
/// friction per contact point, no continuous collision detection.
pub fn rig_parameters(step_s: f64, substeps: usize, iterations: usize) -> IntegrationParameters {
    IntegrationParameters {
        dt: step_s as Real,
        num_solver_iterations: substeps.max(1),
        num_internal_pgs_iterations: iterations.max(1),
        // The probe moves at most a few mm/s against a wall 20 mm thick: it cannot
        // tunnel, and continuous collision detection would only cost time.
        max_ccd_substeps: 0,
        contact_softness: contact_softness(1.0),
        static_contact_softness: contact_softness(1.0),
        contact_recycling: false,
        // Clustering merges the manifolds of a compound's parts before the solver and
        // bent the contact normal on faceted concave arcs by up to ±4.5° (a tangential
        // push from a frictionless wall): fig08 with the ideal sensor went from
        // 0.048 N force RMS with it to 0.011 N without.
        contact_clustering: false,
        // 0.1 mm ahead: the probe moves at most 0.04 mm per step (36 mm/s on approach).
        // Each facet within it is a speculative manifold; 0.5 mm solved 12 % more
        // instructions for the same trace.
        normalized_prediction_distance: 0.0001,
        // One Coulomb friction constraint per contact point, not rapier's default of one
        // per four points plus a twist constraint: the probe rests on one or two points,
        // and the friction force is part of the ground truth the report scores.
        friction_model: FrictionModel::Coulomb,
        ..IntegrationParameters::default()
    }
}

/// The rig's contact softness for a contact whose effective mass is `mass_ratio` times the
/// reference rig's. rapier's soft contact is a spring k = m ω² and damper c = 2ζ m ω on the
/// contact's effective mass m; scaling ω and ζ by 1/√ratio keeps k and c, so the probe sinks
/// as far into the wall under the same load (about 1 µm at 5.4 N, near the Hertz compliance
/// of a 5 mm steel ball on aluminium).
pub fn contact_softness(mass_ratio: f64) -> SpringCoefficients<Real> {
    let scale = (1.0 / mass_ratio).sqrt() as Real;
    SpringCoefficients::new(CONTACT_SOFTNESS_HZ * scale, scale)
}

/// The sensor flexure between the sensor face (`sensor_frame`, in the first body's frame) and
/// the tool: three linear springs of `stiffness_n_per_m` with `damping_n_s_per_m` damping,
/// rotations locked, no contact between the two bodies.
pub fn flexure_joint(
    stiffness_n_per_m: f64,
    damping_n_s_per_m: f64,
    sensor_frame: Pose,
) -> GenericJoint {
    flexure(
        JointAxesMask::ANG_AXES,
        stiffness_n_per_m,
        damping_n_s_per_m,
        sensor_frame,
    )
}

/// The flexure's three linear springs alone, as [`flexure_joint`] makes them, for a tool
/// body whose rotations are held some other way (the body's own locked axes).
pub fn flexure_springs(
    stiffness_n_per_m: f64,
    damping_n_s_per_m: f64,
    sensor_frame: Pose,
) -> GenericJoint {
    flexure(
        JointAxesMask::empty(),
        stiffness_n_per_m,
        damping_n_s_per_m,
        sensor_frame,
    )
}

fn flexure(
    locked: JointAxesMask,
    stiffness_n_per_m: f64,
    damping_n_s_per_m: f64,
    sensor_frame: Pose,
) -> GenericJoint {
    let mut builder = GenericJointBuilder::new(locked)
        .local_frame1(sensor_frame)
        .contacts_enabled(false);
    for axis in [JointAxis::LinX, JointAxis::LinY, JointAxis::LinZ] {
        builder = builder
            .set_motor(
                axis,
                0.0,
                0.0,
                stiffness_n_per_m as Real,
                damping_n_s_per_m as Real,
            )
            .motor_model(axis, MotorModel::ForceBased);
    }
    builder.build()
}

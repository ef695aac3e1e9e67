//! The rapier state a world steps, and the step itself: one piece for the rig and for the
//! benchmark that measures rapier alone.

use rapier3d::prelude::*;

/// Gravity, base frame (z up), m/s².
const GRAVITY: Vector = Vector::new(0.0, 0.0, -9.81);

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

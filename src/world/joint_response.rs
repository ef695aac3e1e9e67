//! One joint's response to a command in joint space, the other joints held where they
//! start, on the chain plant with its drives: what a drive's bandwidth, its backlash and its
//! give are measured on, as a servo engineer measures them on a real arm (a step, a sine, a
//! reversal), with no Cartesian command and no contact in between.

use super::chain_arm::ChainArm;
use super::contact::CollisionSlot;
use super::{ArmPlant, Physics, SimulatedArm, WorldConfig, WorldError};
use crate::robot::JOINT_COUNT;

/// The angles of the driven joint at the end of every physics step, rad.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JointResponse {
    /// What its encoder read (whole counts where the drive counts them).
    pub encoder_rad: Vec<f64>,
    /// Its motor's angle as simulated.
    pub motor_rad: Vec<f64>,
    /// Its link's angle as simulated, beyond the transmission.
    pub link_rad: Vec<f64>,
}

/// Drives joint `joint` (0 = base … 4 = wrist roll) of the chain arm of `config`, at rest at
/// `q0` (rad), through `offsets` (rad from `q0[joint]`, one per physics step of
/// `config.physics_step_s`, the rate fed forward as the servos' is), the others held at `q0`,
/// the probe in free space. Fails on another plant, and when a following error trips the
/// drives.
pub fn joint_response(
    config: &WorldConfig,
    q0: &[f64; JOINT_COUNT],
    joint: usize,
    offsets: &[f64],
) -> Result<JointResponse, WorldError> {
    if config.arm != ArmPlant::Chain {
        return Err(WorldError::DrivesNeedChain);
    }
    let model = config.urdf.model()?;
    let mut physics = Physics::empty(ChainArm::parameters(config)?);
    let mut arm = ChainArm::build(config, &model, q0, &mut physics, CollisionSlot::FIRST)?;
    let dt = config.physics_step_s;
    physics.parameters.dt = dt as rapier3d::prelude::Real;
    let mut response = JointResponse::default();
    let mut previous = *q0;
    for (step, &offset) in offsets.iter().enumerate() {
        let mut q = *q0;
        q[joint] += offset;
        let rate = std::array::from_fn(|i| (q[i] - previous[i]) / dt);
        previous = q;
        arm.set_targets(&mut physics, &q, &rate, dt);
        arm.before_step(&mut physics, dt);
        physics.step();
        arm.after_step(&physics);
        if let Some(error) = arm.following_error() {
            return Err(WorldError::FollowingError {
                time_s: (step + 1) as f64 * dt,
                error,
            });
        }
        response.encoder_rad.push(arm.joint_angles(&physics)[joint]);
        response.motor_rad.push(arm.motor_angles(&physics)[joint]);
        response.link_rad.push(arm.link_angles(&physics)[joint]);
    }
    Ok(response)
}

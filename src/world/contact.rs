//! What both arm plants share of the tool: the probe body on its flexure, the wall it meets,
//! the true contact force read from rapier's solver, and the wrench the flexure passes to
//! the sensor.

use nalgebra::{Isometry3, Point3, Vector3};
use rapier3d::prelude::*;

use super::{Physics, WorldError, convert};
use crate::controller::Wrench;
use crate::workpiece::{TOOL_COLLISION_GROUP, WORKPIECE_COLLISION_GROUP, Workpiece};

/// The probe on its flexure and the wall, as handles into a plant's [`Physics`].
pub struct Probe {
    /// The tool body: the flexure-borne probe, its origin on the `tool` link frame.
    pub body: RigidBodyHandle,
    /// The probe sphere.
    collider: ColliderHandle,
    /// The workpiece wall, once added.
    wall: Option<ColliderHandle>,
    /// Stiffness of the flexure (per axis), N/m.
    flexure_stiffness: f64,
    /// Tool-centre offset in the tool/sensor frame, m.
    sensor_to_tool_centre: Vector3<f64>,
}

impl Probe {
    /// The probe of `body` and `collider`, on a flexure of `flexure_stiffness` (N/m), its
    /// centre `sensor_to_tool_centre` (m) from the sensor frame's origin. The collider is
    /// put in the tool's collision group: it touches the workpiece and nothing else.
    pub fn new(
        physics: &mut Physics,
        body: RigidBodyHandle,
        collider: ColliderHandle,
        flexure_stiffness: f64,
        sensor_to_tool_centre: Vector3<f64>,
    ) -> Self {
        if let Some(c) = physics.colliders.get_mut(collider) {
            c.set_collision_groups(InteractionGroups::new(
                Group::from_bits_truncate(TOOL_COLLISION_GROUP),
                Group::from_bits_truncate(WORKPIECE_COLLISION_GROUP),
                InteractionTestMode::And,
            ));
        }
        Self {
            body,
            collider,
            wall: None,
            flexure_stiffness,
            sensor_to_tool_centre,
        }
    }

    /// Adds the workpiece wall as a fixed collider at `base_from_task`, with Coulomb
    /// friction `friction` against the probe: both colliders carry μ and combine by `Min`,
    /// so the pair's coefficient is μ exactly (one coefficient, no static/dynamic split).
    pub fn add_wall(
        &mut self,
        physics: &mut Physics,
        workpiece: &Workpiece,
        base_from_task: Isometry3<f64>,
        friction: f64,
    ) -> Result<(), WorldError> {
        let shape = workpiece.wall_collider_shape()?;
        let collider = ColliderBuilder::new(shape)
            .position(convert::pose(&base_from_task))
            .collision_groups(InteractionGroups::new(
                Group::from_bits_truncate(WORKPIECE_COLLISION_GROUP),
                Group::from_bits_truncate(TOOL_COLLISION_GROUP),
                InteractionTestMode::And,
            ))
            .friction(friction as Real)
            .friction_combine_rule(CoefficientCombineRule::Min)
            .build();
        self.wall = Some(physics.colliders.insert(collider));
        if let Some(tool) = physics.colliders.get_mut(self.collider) {
            tool.set_friction(friction as Real);
            tool.set_friction_combine_rule(CoefficientCombineRule::Min);
        }
        Ok(())
    }

    /// The wrench the tool applies to the sensor through the flexure, in the sensor frame
    /// about its origin, with the sensor frame at `sensor_b` (base frame): k times the
    /// deflection (what a strain gauge sees); the torque is the lever to the probe centre,
    /// through which a frictionless contact force acts, crossed with that force.
    pub fn flexure_wrench_s(&self, physics: &Physics, sensor_b: &Isometry3<f64>) -> Wrench {
        let Some(tool) = physics.bodies.get(self.body) else {
            return Wrench::default();
        };
        let tool_origin = convert::point(tool.position().translation);
        let deflection = sensor_b.inverse_transform_point(&tool_origin).coords;
        let force = deflection * self.flexure_stiffness;
        Wrench {
            force,
            torque: self.sensor_to_tool_centre.cross(&force),
        }
    }

    /// The probe's centre as simulated, base frame, m.
    pub fn centre_b(&self, physics: &Physics) -> Point3<f64> {
        physics
            .bodies
            .get(self.body)
            .map_or(Point3::origin(), |tool| {
                convert::isometry(tool.position()) * Point3::from(self.sensor_to_tool_centre)
            })
    }

    /// The contact force the wall exerts on the tool, base frame, N, from the solver's
    /// impulses over the last step of `dt` (s): the normal impulses along the manifolds'
    /// normals plus every contact point's friction impulse.
    pub fn contact_force_b(&self, physics: &Physics, dt: f64) -> Vector3<f64> {
        let Some(wall) = self.wall else {
            return Vector3::zeros();
        };
        let Some(pair) = physics.narrow_phase.contact_pair(self.collider, wall) else {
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
        if pair.collider2 == self.collider {
            impulse
        } else {
            -impulse
        }
    }

    /// Whether the tool body's state is finite.
    pub fn is_finite(&self, physics: &Physics) -> bool {
        physics.bodies.get(self.body).is_some_and(|b| {
            let t = b.translation();
            let v = b.linvel();
            [t.x, t.y, t.z, v.x, v.y, v.z].iter().all(|x| x.is_finite())
        })
    }
}

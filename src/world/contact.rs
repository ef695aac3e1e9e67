//! What both arm plants share of the tool: the probe body on its flexure, the wall it meets,
//! the true contact force read from rapier's solver, and the wrench the flexure passes to
//! the sensor.

use nalgebra::{Isometry3, Point3, Vector3};
use rapier3d::prelude::*;

use super::{Physics, convert};
use crate::controller::Wrench;
use crate::workpiece::{TOOL_COLLISION_GROUP, WORKPIECE_COLLISION_GROUP};

/// Which collision-group bits a rig's probe and wall carry in a rapier world: rig `k` of a
/// world shared by several takes the workpiece's and the tool's bits shifted by `2k`, so
/// each probe touches its own wall and nothing else. Rig 0 carries the workpiece's own bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CollisionSlot(u32);

impl CollisionSlot {
    /// How many rigs one world can keep apart: two bits each of rapier's 32.
    pub const COUNT: usize = 16;
    /// The slot of a rig alone in its world.
    pub const FIRST: Self = Self(0);

    /// Slot `index`, if it is below [`Self::COUNT`].
    pub fn new(index: usize) -> Option<Self> {
        (index < Self::COUNT).then_some(Self(index as u32))
    }

    /// Its index, 0 to [`Self::COUNT`] − 1.
    pub fn index(self) -> usize {
        self.0 as usize
    }

    /// The wall collider's groups: it meets this slot's probe only.
    pub fn wall_groups(self) -> InteractionGroups {
        self.groups(WORKPIECE_COLLISION_GROUP, TOOL_COLLISION_GROUP)
    }

    /// The probe collider's groups: it meets this slot's wall only.
    pub fn probe_groups(self) -> InteractionGroups {
        self.groups(TOOL_COLLISION_GROUP, WORKPIECE_COLLISION_GROUP)
    }

    fn groups(self, member: u32, filter: u32) -> InteractionGroups {
        let shift = 2 * self.0;
        InteractionGroups::new(
            Group::from_bits_truncate(member << shift),
            Group::from_bits_truncate(filter << shift),
            InteractionTestMode::And,
        )
    }
}

/// The probe on its flexure and the wall, as handles into a plant's [`Physics`].
pub struct Probe {
    /// The tool body: the flexure-borne probe, its origin on the `tool` link frame.
    pub body: RigidBodyHandle,
    /// The probe sphere.
    collider: ColliderHandle,
    /// The workpiece wall, once added.
    wall: Option<ColliderHandle>,
    /// The collision groups the probe and its wall carry.
    slot: CollisionSlot,
    /// Stiffness of the flexure (per axis), N/m.
    flexure_stiffness: f64,
    /// Tool-centre offset in the tool/sensor frame, m.
    sensor_to_tool_centre: Vector3<f64>,
}

impl Probe {
    /// The probe of `body` and `collider`, on a flexure of `flexure_stiffness` (N/m), its
    /// centre `sensor_to_tool_centre` (m) from the sensor frame's origin. The collider is
    /// put in `slot`'s probe groups: it touches its own workpiece and nothing else.
    pub fn new(
        physics: &mut Physics,
        (body, collider): (RigidBodyHandle, ColliderHandle),
        flexure_stiffness: f64,
        sensor_to_tool_centre: Vector3<f64>,
        slot: CollisionSlot,
    ) -> Self {
        if let Some(c) = physics.colliders.get_mut(collider) {
            c.set_collision_groups(slot.probe_groups());
        }
        Self {
            body,
            collider,
            wall: None,
            slot,
            flexure_stiffness,
            sensor_to_tool_centre,
        }
    }

    /// Adds the workpiece wall, `shape` in the workpiece frame
    /// ([`crate::workpiece::Workpiece::wall_collider_shape`]), as a fixed collider at `base_from_task`, with
    /// Coulomb friction `friction` against the probe: both colliders carry μ and combine by
    /// `Min`, so the pair's coefficient is μ exactly (one coefficient, no static/dynamic
    /// split).
    pub fn add_wall(
        &mut self,
        physics: &mut Physics,
        shape: SharedShape,
        base_from_task: Isometry3<f64>,
        friction: f64,
    ) {
        let collider = ColliderBuilder::new(shape)
            .position(convert::pose(&base_from_task))
            .collision_groups(self.slot.wall_groups())
            .friction(friction as Real)
            .friction_combine_rule(CoefficientCombineRule::Min)
            .build();
        self.wall = Some(physics.colliders.insert(collider));
        if let Some(tool) = physics.colliders.get_mut(self.collider) {
            tool.set_friction(friction as Real);
            tool.set_friction_combine_rule(CoefficientCombineRule::Min);
        }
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

    /// The probe sphere's collider.
    pub fn collider(&self) -> ColliderHandle {
        self.collider
    }

    /// The wall collider, once added: it hangs on no body, so a world that drops the rig
    /// removes it on its own.
    pub fn wall(&self) -> Option<ColliderHandle> {
        self.wall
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_slot_carries_the_workpieces_own_bits() {
        let slot = CollisionSlot::FIRST;
        assert_eq!(
            slot.wall_groups().memberships.bits(),
            WORKPIECE_COLLISION_GROUP
        );
        assert_eq!(slot.wall_groups().filter.bits(), TOOL_COLLISION_GROUP);
        assert_eq!(slot.probe_groups().memberships.bits(), TOOL_COLLISION_GROUP);
        assert_eq!(slot.probe_groups().filter.bits(), WORKPIECE_COLLISION_GROUP);
    }

    #[test]
    fn each_probe_meets_its_own_wall_and_no_other() {
        let slots: Vec<CollisionSlot> = (0..CollisionSlot::COUNT)
            .map(|i| CollisionSlot::new(i).unwrap())
            .collect();
        for probe in &slots {
            for wall in &slots {
                assert_eq!(
                    probe.probe_groups().test(wall.wall_groups()),
                    probe == wall,
                    "probe {} against wall {}",
                    probe.index(),
                    wall.index()
                );
            }
            for other in &slots {
                assert!(!probe.probe_groups().test(other.probe_groups()));
                assert!(!probe.wall_groups().test(other.wall_groups()));
            }
        }
        assert_eq!(CollisionSlot::new(CollisionSlot::COUNT), None);
    }
}

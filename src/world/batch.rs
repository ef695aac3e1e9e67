//! Several rigs in one rapier world, stepped in lockstep: each rig's bodies in a collision
//! slot of their own ([`CollisionSlot`]), so each probe touches its own wall and nothing
//! else. Why: much of a rapier step is a fixed cost per world, not per body (the island, the
//! broad phase, the solver's set-up), so rigs that share a world share that cost
//! (`docs/benchmarks.md`).
//!
//! Each rig's run must stay, bit for bit, the run it makes alone. The rigs share no body, no
//! joint and no contact, rapier computes each contact from its own pair, and the solver's SIMD
//! lanes do the same arithmetic whatever the other lanes hold (`enhanced-determinism` fixes
//! the rest). What can differ is the order in which the solver visits one probe's contact
//! manifolds, a Gauss–Seidel order. rapier 0.36 puts a pair's first manifold in the pair's
//! colour and its others in a shared overflow list, then packs them, in that order, into SIMD
//! groups of four manifolds of distinct bodies: a group is solved as soon as it fills, the
//! partly filled ones after all full ones. So:
//!
//! - a world holds at most [`WorldBatch::CAPACITY`] = 3 rigs. With at most three dynamic
//!   bodies in contact no group of four can fill, and each probe's manifolds land in the
//!   groups 0, 1, 2, … in their list order, solved in that order, as alone. Measured on the
//!   1000 variants of `sweeps/fig08_robustness.toml`: every result bit for bit its `run-one`
//!   with three to a world; with four, 3 of the first 96 variants differed, with sixteen 747
//!   of 1000.
//! - what rapier does not promise: the overflow list is shared, and a removal from it swaps
//!   its last entry into the gap, so another rig's removal could reorder one probe's overflow
//!   manifolds when it has two or more at once (a probe in a corner). None of the 1000
//!   variants showed a difference; `sweep run --batch 1` runs every variant in a world of
//!   its own.
//! - only the chain plant shares a world: the multibody's manifolds are solved from one
//!   generic list, in insertion order.
//!
//! Lockstep means every rig in the world takes part in every step: a rig whose run ended
//! leaves the world ([`WorldBatch::remove`]) before the next step, and every rig's next step
//! must be as long as the world's. `tests/lockstep.rs` holds each run to its run alone.

use nalgebra::Point3;
use rapier3d::prelude::{IntegrationParameters, Real};
use thiserror::Error;

use super::contact::CollisionSlot;
use super::{ArmPlant, Physics, Rig, WorldConfig, WorldError};
use crate::workpiece::Workpiece;

/// One rapier world holding up to [`WorldBatch::CAPACITY`] rigs.
pub struct WorldBatch {
    physics: Physics,
    /// The integration parameters every rig in it needs, as the first one set them (the
    /// world's own `dt` is set again at every step).
    parameters: Option<IntegrationParameters>,
    /// Which collision slots hold a rig.
    taken: [bool; WorldBatch::CAPACITY],
}

/// Why a rig cannot join a batch.
#[derive(Debug, Error)]
pub enum BatchError {
    /// Every collision slot holds a rig.
    #[error("the batch holds {} rigs already", WorldBatch::CAPACITY)]
    Full,
    /// Its plant is not the chain: the reference's contact manifolds share one list in the
    /// solver, so it runs alone.
    #[error("only the chain plant shares a world")]
    Plant,
    /// Its rapier world steps otherwise (step length, solver, contact softness): it can only
    /// run in a world of its own.
    #[error("its rapier world steps otherwise than the batch's")]
    OtherParameters,
    /// Its probe collider would come after its wall in the world's index order, where a world
    /// of its own puts it before: its contact would be computed from the other side.
    #[error("its probe would follow its wall in the batch world's collider order")]
    PairOrder,
    /// The rig could not be built.
    #[error(transparent)]
    World(#[from] WorldError),
}

impl Default for WorldBatch {
    fn default() -> Self {
        Self::new()
    }
}

impl WorldBatch {
    /// The most rigs one world holds: one fewer than rapier's SIMD width (see the module
    /// doc).
    pub const CAPACITY: usize = 3;

    /// An empty batch: its first rig sets how its world steps.
    pub fn new() -> Self {
        Self {
            physics: Physics::empty(IntegrationParameters::default()),
            parameters: None,
            taken: [false; Self::CAPACITY],
        }
    }

    /// How many rigs it holds.
    pub fn len(&self) -> usize {
        self.taken.iter().filter(|taken| **taken).count()
    }

    /// Whether it holds no rig.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Builds a rig of `config` into the batch's world, the tool centre at `start_t` (task
    /// frame, m), its settling under way ([`Rig::build`]); it takes part in every step from
    /// the next one.
    pub fn add(
        &mut self,
        config: WorldConfig,
        workpiece: &Workpiece,
        start_t: Point3<f64>,
    ) -> Result<Rig, BatchError> {
        if config.arm != ArmPlant::Chain {
            return Err(BatchError::Plant);
        }
        let parameters = Rig::parameters(&config)?;
        match self.parameters {
            Some(ours) if ours != parameters => return Err(BatchError::OtherParameters),
            Some(_) => {}
            None => {
                self.physics.parameters = parameters;
                self.parameters = Some(parameters);
            }
        }
        let index = self
            .taken
            .iter()
            .position(|taken| !taken)
            .ok_or(BatchError::Full)?;
        let slot = CollisionSlot::new(index).ok_or(BatchError::Full)?;
        let rig = Rig::build(config, workpiece, start_t, &mut self.physics, slot)?;
        self.taken[index] = true;
        // rapier orders a contact pair by collider index and computes its contact from the
        // first collider's side: the same bits as alone need the probe before the wall, as
        // it is in a world of its own (the probe is built first).
        let handles = rig.handles();
        if let Some(wall) = handles.wall
            && handles.probe.into_raw_parts().0 > wall.into_raw_parts().0
        {
            self.remove(&rig);
            return Err(BatchError::PairOrder);
        }
        Ok(rig)
    }

    /// Takes `rig`'s bodies and wall out of the world and frees its slot. The wall goes
    /// first: rapier hands freed indices out again last-freed first, so the next rig's probe
    /// collider takes the probe's index and its wall the wall's, in the order a world of its
    /// own gives them (see [`Self::add`]).
    pub fn remove(&mut self, rig: &Rig) {
        let handles = rig.handles();
        if let Some(wall) = handles.wall {
            self.physics.remove_collider(wall);
        }
        for body in handles.bodies {
            self.physics.remove_body(body);
        }
        self.taken[rig.slot().index()] = false;
    }

    /// Whether `rig` can take the world's next step: it has a motion under way whose next
    /// step rapier takes as long as the world's.
    pub fn can_step(&self, rig: &Rig) -> bool {
        match (rig.steps_left(), self.parameters) {
            (Some((_, dt)), Some(parameters)) => dt as Real == parameters.dt,
            _ => false,
        }
    }

    /// One physics step of every rig in the world, `rig` finding each in `members`: each
    /// readies its step, rapier steps them all at once, and each takes the step in. Every rig
    /// in the world must be among them and [`Self::can_step`].
    pub fn step<T>(&mut self, members: &mut [T], mut rig: impl FnMut(&mut T) -> &mut Rig) {
        let Some(parameters) = self.parameters else {
            return;
        };
        debug_assert_eq!(members.len(), self.len(), "every rig takes part in a step");
        self.physics.parameters.dt = parameters.dt;
        for member in members.iter_mut() {
            rig(member).before_step(&mut self.physics);
        }
        self.physics.step();
        for member in members.iter_mut() {
            rig(member).after_step(&self.physics);
        }
    }
}

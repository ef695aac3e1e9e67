//! Many scenarios run at once in shared rapier worlds ([`WorldBatch`]), each by its own
//! controller, in lockstep: every physics step steps every rig in the world, and each rig's
//! controller is served the moment its period's motion is over. It is how `sweep run` runs
//! its variants: each variant's record is, bit for bit, the one it makes alone (the
//! `tests/lockstep.rs` check).
//!
//! Scenarios whose rapier worlds step alike (step length, solver, contact softness) share
//! one; the others wait for a world of their own kind after it. A scenario on the ideal plant
//! or the multibody plant runs alone. So does one whose controller's period splits into
//! physics steps of another length than the world's: it leaves the world at that period, and
//! its run is made again alone. Why a world holds three rigs, and what keeps each run its
//! own, is in [`WorldBatch`].

use std::collections::VecDeque;
use std::time::Instant;

use crate::controller::{BoxedController, FrictionCompensation, HardwareInterface};
use crate::replay::{ControllerSource, LawRun, alone, first_controller, law_run, run_first};
use crate::report::RunCost;
use crate::runner::{RunRecord, Session};
use crate::scenario::{PlantKind, Scenario};
use crate::world::{BatchError, Rig, WorldBatch, WorldError};

/// The most rigs one world holds, and the default batch ([`WorldBatch::CAPACITY`]).
pub const MAX_BATCH: usize = WorldBatch::CAPACITY;

/// Runs the first controller `source` makes for each scenario, up to `batch` rigs (1 to
/// [`MAX_BATCH`]) to a world, handing each run to `done` with the scenario's index as it ends,
/// or why it could not be made (the controller source's reason, the plant's error). A run's
/// wall time is its share of its world's: each stretch of the world's time split evenly
/// among the rigs it held.
pub fn replay_first(
    scenarios: &[Scenario],
    source: &dyn ControllerSource,
    batch: usize,
    mut done: impl FnMut(usize, Result<LawRun, String>),
) {
    let mut jobs = VecDeque::new();
    for (index, scenario) in scenarios.iter().enumerate() {
        match first_controller(scenario, source) {
            Err(error) => done(index, Err(error)),
            Ok(controller) if scenario.spec.plant.kind == PlantKind::Rapier => {
                jobs.push_back(Job {
                    index,
                    scenario,
                    controller,
                })
            }
            Ok(controller) => done(index, alone(scenario, controller)),
        }
    }
    run_jobs(jobs, batch.clamp(1, MAX_BATCH), |index, outcome| {
        let scenario = &scenarios[index];
        done(
            index,
            match outcome {
                Outcome::Ran {
                    law,
                    compensation,
                    record,
                    cost,
                } => Ok(law_run(scenario, law, compensation, record, Some(cost))),
                Outcome::Failed(error) => Err(error.to_string()),
                Outcome::Alone => run_first(scenario, source),
            },
        );
    });
}

/// A scenario waiting for a slot, with its controller.
struct Job<'a> {
    index: usize,
    scenario: &'a Scenario,
    controller: BoxedController,
}

/// What became of a job.
enum Outcome {
    /// It ran to its end in the batch.
    Ran {
        law: String,
        compensation: FrictionCompensation,
        record: RunRecord,
        cost: RunCost,
    },
    /// It cannot share the batch's world: run it alone.
    Alone,
    /// Its rig could not be built or settled.
    Failed(WorldError),
}

/// A job's run in the batch.
struct Member {
    index: usize,
    law: String,
    compensation: FrictionCompensation,
    controller: BoxedController,
    /// Its share of the world's wall time so far, s.
    wall_time_s: f64,
    session: Session<Rig>,
    /// Whether its settling is over (its run has begun).
    settled: bool,
    /// The error its settling ended with.
    failed: Option<WorldError>,
}

impl Member {
    /// `job`'s run on `rig`, its settling under way.
    fn new(job: Job<'_>, rig: Rig) -> Self {
        let controller = job.controller;
        let session = Session::new(
            rig,
            controller.period_s(),
            controller.setpoint_n(),
            job.scenario.max_duration_s,
        );
        Self {
            index: job.index,
            law: controller.name().to_owned(),
            compensation: controller.friction_compensation(),
            controller,
            wall_time_s: 0.0,
            session,
            settled: false,
            failed: None,
        }
    }

    /// Once its motion is over: completes the step it carried out (or begins the run after
    /// the settling), then reads, asks the controller and starts the next step's motion.
    fn serve(&mut self) {
        if self.session.hardware().steps_left().is_some() {
            return;
        }
        let outcome = self.session.hardware_mut().take_outcome();
        if !self.settled {
            if let Some(Err(error)) = outcome {
                self.failed = Some(error);
                return;
            }
            self.settled = true;
        } else if let Some(written) = outcome {
            // The motion of the step it accepted is over. Whether the period was recorded
            // shows in the session's end.
            let _ = self.session.complete(written);
        }
        let Some(step) = self.session.decide(self.controller.as_mut()) else {
            return;
        };
        let Some(command) = self.session.accept(&step) else {
            return;
        };
        if let Err(error) = self.session.hardware_mut().write(&command) {
            let _ = self.session.complete(Err(error));
        }
    }

    /// Whether it leaves the world before the next step, and why: its run is over, or its
    /// next step is not the world's.
    fn leaves(&self, batch: &WorldBatch) -> Option<Leaving> {
        if self.failed.is_some() {
            Some(Leaving::Failed)
        } else if self.session.end().is_some() {
            Some(Leaving::Done)
        } else if !batch.can_step(self.session.hardware()) {
            Some(Leaving::OutOfStep)
        } else {
            None
        }
    }

    fn into_outcome(self, leaving: Leaving) -> Outcome {
        match (leaving, self.failed) {
            (Leaving::Failed, Some(error)) => Outcome::Failed(error),
            (Leaving::Done, _) => Outcome::Ran {
                cost: RunCost {
                    physics_steps: self.session.hardware().physics_steps(),
                    wall_time_s: self.wall_time_s,
                },
                law: self.law,
                compensation: self.compensation,
                record: self.session.into_record(),
            },
            _ => Outcome::Alone,
        }
    }
}

/// Why a member leaves the world.
#[derive(Debug, Clone, Copy)]
enum Leaving {
    Done,
    Failed,
    OutOfStep,
}

/// Runs the jobs `slots` at a time in one world, a freed slot taken by the next job at once,
/// handing each job's index and outcome to `ended` as it ends. Jobs whose world steps otherwise
/// than the first's wait for a world of their own kind, after it.
fn run_jobs(mut queue: VecDeque<Job<'_>>, slots: usize, mut ended: impl FnMut(usize, Outcome)) {
    while !queue.is_empty() {
        queue = run_batch(queue, slots, &mut ended);
    }
}

/// Runs as many of the jobs as can share the first one's world, `slots` at a time; returns
/// the ones that cannot, in order.
fn run_batch<'a>(
    mut queue: VecDeque<Job<'a>>,
    slots: usize,
    ended: &mut impl FnMut(usize, Outcome),
) -> VecDeque<Job<'a>> {
    let mut other_kind = VecDeque::new();
    let mut batch = WorldBatch::new();
    let mut members: Vec<Member> = Vec::with_capacity(slots);
    let mut clock = Instant::now();
    loop {
        while members.len() < slots
            && let Some(job) = queue.pop_front()
        {
            let scenario = job.scenario;
            let config = scenario.world_config();
            match batch.add(config, &scenario.workpiece, scenario.tool_start_t()) {
                Ok(rig) => members.push(Member::new(job, rig)),
                Err(BatchError::World(error)) => ended(job.index, Outcome::Failed(error)),
                Err(BatchError::OtherParameters) => other_kind.push_back(job),
                Err(BatchError::PairOrder | BatchError::Plant) => {
                    ended(job.index, Outcome::Alone);
                }
                Err(BatchError::Full) => {
                    queue.push_front(job);
                    break;
                }
            }
        }
        if members.is_empty() {
            return other_kind;
        }
        for member in &mut members {
            member.serve();
        }
        let mut k = 0;
        while k < members.len() {
            match members[k].leaves(&batch) {
                Some(leaving) => {
                    let member = members.remove(k);
                    batch.remove(member.session.hardware());
                    ended(member.index, member.into_outcome(leaving));
                }
                None => k += 1,
            }
        }
        if !members.is_empty() {
            batch.step(&mut members, |member| member.session.hardware_mut());
            let now = Instant::now();
            let share = (now - clock).as_secs_f64() / members.len() as f64;
            clock = now;
            for member in &mut members {
                member.wall_time_s += share;
            }
        }
    }
}

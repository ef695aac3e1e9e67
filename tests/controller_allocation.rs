//! One controller update allocates nothing, in any phase: counted by a global allocator
//! wrapper.

use std::alloc::{GlobalAlloc, Layout, System};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::Point2;
use scorbot_sim::controller::{
    FinishReason, FuzzySets, FuzzyStepLaw, HardwareInterface, LoopClosure, Phase, StepLaw,
    StopReason, TrackingConfig, TrackingController,
};
use scorbot_sim::plant::{SpringWallPlant, Wall};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The floor y = -0.02 for |x| ≤ 10 mm, 20 mm below the probe's start: the probe, tracking
/// along it, runs off its end, loses contact and never finds it again.
struct Ledge;

impl Wall for Ledge {
    fn penetration(&self, p: Point2<f64>, r: f64) -> nalgebra::Vector2<f64> {
        let depth = if p.x.abs() <= 0.010 {
            r - (p.y + 0.02)
        } else {
            0.0
        };
        nalgebra::Vector2::new(0.0, depth.max(0.0))
    }
}

/// Runs `config`'s fuzzy controller on the ledge for `periods`, failing at the first update
/// that allocates; returns how many updates ended in each phase, by name, and the last phase.
fn updates_per_phase(
    config: TrackingConfig,
    periods: usize,
) -> (BTreeMap<&'static str, usize>, Phase) {
    let law = StepLaw::Fuzzy(FuzzyStepLaw::new(FuzzySets::default()).unwrap());
    let mut controller = TrackingController::new(config, law).unwrap();
    let mut plant = SpringWallPlant::new(Ledge, 5000.0, 0.005, Point2::origin());
    let mut phases = Vec::with_capacity(periods);
    for _ in 0..periods {
        let measurement = plant.read().unwrap();
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        let step = controller.update(&measurement);
        let after = ALLOCATIONS.load(Ordering::SeqCst);
        assert_eq!(
            before,
            after,
            "update allocated in phase {}",
            step.phase.name()
        );
        plant.write(&step.command).unwrap();
        phases.push(step.phase.name());
    }
    let mut counts = BTreeMap::new();
    for phase in phases {
        *counts.entry(phase).or_insert(0) += 1;
    }
    (counts, controller.phase())
}

/// Every phase is entered, and updated in, in one of two runs: one runs off the ledge
/// (approach, tracking, recovering once contact is lost, and the safety stop once it has been
/// lost for `max_contact_loss_s`), the other ends its travel on it (approach, tracking,
/// finished). One test, not two: the counter is global, and tests run side by side.
#[test]
fn update_allocates_nothing_in_any_phase() {
    let config = TrackingConfig::default();
    let (lost, end) = updates_per_phase(config, 2000);
    let names: Vec<_> = lost.keys().copied().collect();
    assert_eq!(
        names,
        ["approach", "recovering", "stopped", "tracking"],
        "{lost:?}"
    );
    assert!(
        matches!(end, Phase::Stopped(StopReason::ContactLost { .. })),
        "{end:?}"
    );
    // Recovering from the period contact was lost to the last within `max_contact_loss_s` of
    // it (the time stamps to rounding), then held stopped to the end.
    let recovering = lost["recovering"] as f64;
    let (period, allowed) = (config.period_s, config.max_contact_loss_s);
    assert!(
        (recovering - 1.0) * period <= allowed + 1e-9 && allowed < recovering * period + 1e-9,
        "{recovering} periods recovering, {allowed} s allowed"
    );
    assert!(lost["stopped"] > 1, "{lost:?}");

    let travel = TrackingConfig {
        loop_closure: LoopClosure {
            max_travel_m: Some(0.005),
            ..LoopClosure::default()
        },
        ..config
    };
    let (finished, end) = updates_per_phase(travel, 1000);
    let names: Vec<_> = finished.keys().copied().collect();
    assert_eq!(names, ["approach", "finished", "tracking"], "{finished:?}");
    assert_eq!(end, Phase::Finished(FinishReason::TravelDone));
    assert!(finished["finished"] > 1, "{finished:?}");
}

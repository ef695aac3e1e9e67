//! One controller update allocates nothing: counted by a global allocator wrapper.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::Point2;
use scorbot_sim::controller::{
    FuzzySets, FuzzyStepLaw, HardwareInterface, StepLaw, TrackingConfig, TrackingController,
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

/// The wall y = -0.02.
struct Floor;

impl Wall for Floor {
    fn penetration(&self, p: Point2<f64>, r: f64) -> nalgebra::Vector2<f64> {
        let depth = r - (p.y + 0.02);
        nalgebra::Vector2::new(0.0, depth.max(0.0))
    }
}

#[test]
fn update_allocates_nothing_in_any_phase() {
    let law = StepLaw::Fuzzy(FuzzyStepLaw::new(FuzzySets::default()).unwrap());
    let mut controller = TrackingController::new(TrackingConfig::default(), law).unwrap();
    let mut plant = SpringWallPlant::new(Floor, 5000.0, 0.005, Point2::origin());
    let mut phases = std::collections::BTreeSet::new();
    let mut steps = Vec::with_capacity(2000);
    for _ in 0..2000 {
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
        steps.push(step);
    }
    phases.extend(steps.iter().map(|s| s.phase.name()));
    assert!(
        phases.contains("approach") && phases.contains("tracking"),
        "{phases:?}"
    );
}

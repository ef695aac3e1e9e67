//! Cost of one controller update (fuzzy inference + tracking law) and of the fuzzy inference
//! alone. `cargo bench --bench controller_update`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Isometry3, Point3, Vector3};
use scorbot_sim::controller::{
    FuzzySets, FuzzyStepLaw, Measurement, StepLaw, TrackingConfig, TrackingController, Wrench,
};

fn update(c: &mut Criterion) {
    let law = FuzzyStepLaw::new(FuzzySets::default()).unwrap();
    let mut controller =
        TrackingController::new(TrackingConfig::default(), StepLaw::Fuzzy(law.clone())).unwrap();
    // In contact on a wall below the tool, 0.4 N under the set point: PM and ZO both fire.
    let force = TrackingConfig::default().setpoint_n - 0.4;
    let mut measurement = Measurement {
        time_s: 0.0,
        tool_centre_t: Point3::new(0.0, 0.0, 0.0),
        pose_t_s: Isometry3::identity(),
        wrench_s: Wrench {
            force: Vector3::new(0.0, force, 0.0),
            torque: Vector3::zeros(),
        },
    };
    c.bench_function("tracking_update_in_contact", |b| {
        b.iter(|| {
            measurement.time_s += 0.01;
            black_box(controller.update(black_box(&measurement)))
        })
    });
    c.bench_function("fuzzy_step_two_rules", |b| {
        b.iter(|| black_box(law.step_m(black_box(0.4))))
    });
}

criterion_group!(benches, update);
criterion_main!(benches);

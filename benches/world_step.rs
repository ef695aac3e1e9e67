//! Cost of the closed loop in the rapier world: 5 s of `paper_fig8` (approach, first contact,
//! tracking along the bottom wall) with the realistic sensor, 5000 physics steps at 1 ms.
//! `cargo bench --bench world_step`; divide by 5000 for the cost of one physics step and
//! 5 s by it for the real-time factor.

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use scorbot_sim::scenario::Scenario;
use scorbot_sim::world::{World, WorldConfig};

fn closed_loop(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/fig08_path.toml");
    let scenario = Scenario::load(&path).unwrap();
    let config = WorldConfig {
        urdf_path: Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scorbot_er7.urdf"),
        ..scenario.world_config()
    };
    let start = scenario.tool_start_t();
    let mut group = c.benchmark_group("world");
    group.sample_size(10);
    group.bench_function("fig08_first_5_s_closed_loop", |b| {
        b.iter_batched(
            || {
                let world = World::new(config.clone(), &scenario.workpiece, start).unwrap();
                (world, scenario.controller.clone())
            },
            |(mut world, mut controller)| {
                black_box(scorbot_sim::runner::run(
                    &mut controller,
                    &mut world,
                    5.0,
                    |_, _| {},
                ))
            },
            criterion::BatchSize::LargeInput,
        )
    });
    group.finish();
}

criterion_group!(benches, closed_loop);
criterion_main!(benches);

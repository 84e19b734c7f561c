//! Criterion benchmarks of the kitchen's physics: one env step of the whole scene (40 rapier steps of one solver iteration, of 4, and 10 steps) under servo targets wandering about the arm's pose.
#![allow(clippy::unwrap_used)] // a failed unwrap is a failed test (or benchmark)

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use sisl_envs::kitchen::{KitchenModel, KitchenSim};

fn sim_step(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/kitchen/kitchen-model.json");
    let model = KitchenModel::load(&path).unwrap();
    let mut g = c.benchmark_group("kitchen");
    g.throughput(Throughput::Elements(1));
    // The default: MuJoCo's 40 substeps of 2 ms, one solver iteration each; then at rapier's default 4
    // iterations, and the smoke preset's 10 substeps of 8 ms at 4 (docs/kitchen.md: their one-step errors).
    for (name, substeps, iterations) in [("sim_step", 40, 1), ("sim_step_4_iterations", 40, 4), ("sim_step_10_substeps", 10, 4)] {
        bench(&mut g, &model, name, substeps, iterations);
    }
}

fn bench(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    model: &KitchenModel,
    name: &str,
    substeps: usize,
    iterations: usize,
) {
    let fresh = || KitchenSim::new(model, substeps).with_solver_iterations(iterations);
    let mut sim = fresh();
    let mut k = 0u64;
    g.bench_function(name, |b| {
        b.iter(|| {
            k += 1;
            let q = sim.robot_qpos();
            // A small deterministic wander of the servo targets about the current pose.
            let targets: [f64; 9] = std::array::from_fn(|i| q[i] + 0.05 * ((k as f64 * 0.7 + i as f64 * 1.3).sin()));
            sim.set_servo_targets(black_box(&targets));
            sim.step();
            if k.is_multiple_of(280) {
                sim = fresh();
            }
        })
    });
}

criterion_group!(benches, sim_step);
criterion_main!(benches);

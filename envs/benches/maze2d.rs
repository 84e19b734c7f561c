//! Criterion benchmarks of Maze2D: one env step, one reset, one waypoint-oracle action, and its planning.
#![allow(clippy::unwrap_used)] // a failed unwrap is a failed test (or benchmark)

use std::hint::black_box;
use std::path::Path;
use std::sync::Arc;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::RngExt;
use sisl_core::rng::seeded;
use sisl_envs::maze2d::{Maze2d, Maze2dConfig, Maze2dWorld, WaypointOracle};
use sisl_envs::{Env, TaskSet};

fn world() -> Arc<Maze2dWorld> {
    let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
    Maze2dWorld::load(&Maze2dConfig::default(), &configs).expect("configs/maze2d loads")
}

/// Env steps under uniform random actions, resetting when an episode ends (as a data loop does).
fn env_step(c: &mut Criterion) {
    let world = world();
    let mut env = Maze2d::new(world);
    let mut rng = seeded(0, 0);
    let actions: Vec<[f32; 2]> = (0..4096).map(|_| [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)]).collect();
    env.reset(TaskSet::Train, 0, 0).unwrap();
    let mut g = c.benchmark_group("maze2d");
    g.throughput(Throughput::Elements(1));
    let mut i = 0usize;
    let mut episode = 0u64;
    g.bench_function("env_step", |b| {
        b.iter(|| {
            let s = env.step(black_box(&actions[i % actions.len()]));
            i += 1;
            if s.done() {
                episode += 1;
                env.reset(TaskSet::Train, 0, episode).unwrap();
            }
            s
        })
    });
    let mut seed = 0u64;
    g.bench_function("reset", |b| {
        b.iter(|| {
            seed += 1;
            env.reset(TaskSet::Offline, (seed % 40) as usize, seed).unwrap()
        })
    });
    g.finish();
}

/// One oracle action (the per-step cost of the expert) and one plan (the per-episode cost).
fn oracle(c: &mut Criterion) {
    let world = world();
    let task = world.task(TaskSet::Offline, 1).unwrap();
    let start = [task.start[0] as f64, task.start[1] as f64];
    let mut rng = seeded(0, 1);
    let mut g = c.benchmark_group("maze2d_oracle");
    let mut oracle = WaypointOracle::plan(&world.config.oracle, &world.layout, start, task.goal, &mut rng).unwrap();
    g.bench_function("act", |b| b.iter(|| oracle.act(black_box(start), black_box([0.1, -0.2]))));
    g.bench_function("plan", |b| {
        b.iter(|| WaypointOracle::plan(&world.config.oracle, &world.layout, black_box(start), task.goal, &mut rng).unwrap())
    });
    g.finish();
}

criterion_group!(benches, env_step, oracle);
criterion_main!(benches);

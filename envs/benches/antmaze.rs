//! Criterion benchmarks of AntMaze: one env step under the gait oracle, one reset, one oracle action.
#![allow(clippy::unwrap_used)] // a failed unwrap is a failed test (or benchmark)

use std::hint::black_box;
use std::path::Path;
use std::sync::Arc;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use sisl_core::rng::seeded;
use sisl_envs::antmaze::{AntMaze, AntMazeConfig, AntMazeExpert, AntMazeWorld};
use sisl_envs::expert::Expert;
use sisl_envs::{Env, TaskSet};

fn world() -> Arc<AntMazeWorld> {
    let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
    AntMazeWorld::load(&AntMazeConfig::default(), &configs).expect("configs/antmaze loads")
}

/// Env steps under the oracle's actions (recorded once, so the bench times the physics alone),
/// resetting when an episode ends as a data loop does.
fn env_step(c: &mut Criterion) {
    let world = world();
    let mut env = AntMaze::new(world.clone());
    let mut expert = AntMazeExpert::new(world);
    let mut rng = seeded(0, 0);
    env.reset(TaskSet::Offline, 0, 0).unwrap();
    expert.begin(TaskSet::Offline, 0, env.observation(), &mut rng).unwrap();
    let mut actions = vec![[0f32; 8]; 1000];
    for a in actions.iter_mut() {
        expert.act(env.observation(), a);
        env.step(a);
    }
    env.reset(TaskSet::Offline, 0, 0).unwrap();
    let mut g = c.benchmark_group("antmaze");
    g.throughput(Throughput::Elements(1));
    let mut i = 0usize;
    let mut episode = 0u64;
    g.bench_function("env_step", |b| {
        b.iter(|| {
            let s = env.step(black_box(&actions[i % actions.len()]));
            i += 1;
            if s.done() || i.is_multiple_of(actions.len()) {
                episode += 1;
                env.reset(TaskSet::Offline, 0, episode).unwrap();
            }
            s
        })
    });
    let mut seed = 0u64;
    g.bench_function("reset", |b| {
        b.iter(|| {
            seed += 1;
            env.reset(TaskSet::Offline, (seed % 50) as usize, seed).unwrap()
        })
    });
    let mut out = [0f32; 8];
    let obs = env.observation().to_vec();
    g.bench_function("oracle_act", |b| b.iter(|| expert.act(black_box(&obs), &mut out)));
    g.finish();
}

criterion_group!(benches, env_step);
criterion_main!(benches);

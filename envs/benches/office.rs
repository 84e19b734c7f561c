//! Criterion benchmarks of the office: one env step (IK, 10 physics steps at 240 Hz, the observation and the reward) under the scripted expert's actions, and under random actions.
#![allow(clippy::unwrap_used)] // a failed unwrap is a failed test (or benchmark)

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use sisl_core::rng::seeded;
use sisl_envs::expert::Expert;
use sisl_envs::office::{Office, OfficeConfig, OfficeExpert, OfficeWorld};
use sisl_envs::{Env, TaskSet};

fn env_step(c: &mut Criterion) {
    let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
    let world = OfficeWorld::load(&OfficeConfig::default(), &configs).unwrap();
    let mut g = c.benchmark_group("office");
    g.throughput(Throughput::Elements(1));
    let (mut env, mut expert) = (Office::new(world.clone()), OfficeExpert::new(world.clone()));
    let mut a = [0.0f32; 8];
    let mut episode = 0u64;
    let reset = |env: &mut Office, expert: &mut OfficeExpert, episode: &mut u64| {
        *episode += 1;
        let task = (*episode % 50) as usize;
        env.reset(TaskSet::Offline, task, *episode).unwrap();
        expert.begin(TaskSet::Offline, task, env.observation(), &mut seeded(*episode, 0)).unwrap();
    };
    reset(&mut env, &mut expert, &mut episode);
    g.bench_function("env_step_expert", |b| {
        b.iter(|| {
            expert.act(env.observation(), &mut a);
            if env.step(black_box(&a)).done() {
                reset(&mut env, &mut expert, &mut episode);
            }
        })
    });
    let mut k = 0u64;
    g.bench_function("env_step_random", |b| {
        b.iter(|| {
            k += 1;
            let a: [f32; 8] = std::array::from_fn(|i| (k as f32 * 0.37 + i as f32 * 1.7).sin() * 0.8);
            if env.step(black_box(&a)).done() {
                reset(&mut env, &mut expert, &mut episode);
            }
        })
    });
}

criterion_group!(benches, env_step);
criterion_main!(benches);

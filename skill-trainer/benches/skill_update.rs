//! Criterion benchmark of one skill-model update (Eq. 1 + Adam) at the paper's sizes, batch 128; threads via RAYON_NUM_THREADS.
#![allow(clippy::unwrap_used)] // a failed unwrap is a failed test (or benchmark)

use criterion::{Criterion, criterion_group, criterion_main};
use rand::RngExt;
use sisl_config::SkillTrainConfig;
use sisl_core::rng::seeded;
use sisl_nets::SkillBatch;
use sisl_skill_trainer::SkillTrainer;

fn update(c: &mut Criterion) {
    sisl_nets::allocator::keep_tensor_memory();
    let mut g = c.benchmark_group("skill_update");
    g.sample_size(20);
    // One gradient shard per thread (as `skills.threads` sets it) and the whole batch at once.
    let threads = rayon::current_num_threads();
    for (name, shards) in [("paper_sizes", threads), ("paper_sizes_unsharded", 1)] {
        let cfg = SkillTrainConfig { threads: shards, ..SkillTrainConfig::default() };
        let mut trainer = SkillTrainer::new(&cfg, 4, 2);
        let mut rng = seeded(0, 0);
        let model_cfg = trainer.model().config().clone();
        let n = cfg.batch_size * model_cfg.horizon;
        let states: Vec<f32> = (0..n * 4).map(|_| rng.random_range(0.0..20.0)).collect();
        let actions: Vec<f32> = (0..n * 2).map(|_| rng.random_range(-1.0..1.0)).collect();
        g.bench_function(name, |b| {
            b.iter(|| {
                let batch = SkillBatch::from_windows(states.clone(), actions.clone(), &model_cfg, trainer.device());
                trainer.step(&batch)
            })
        });
    }
    g.finish();
}

criterion_group!(benches, update);
criterion_main!(benches);

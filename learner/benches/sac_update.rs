//! Criterion benchmark of one flat SAC update (twin Q with Polyak targets, tanh-Gaussian policy, auto entropy) at Maze2D's paper sizes: [256]×4 networks, batch 1024; threads via RAYON_NUM_THREADS.
#![allow(clippy::unwrap_used)] // a failed unwrap is a failed test (or benchmark)

use burn::tensor::Device;
use criterion::{Criterion, criterion_group, criterion_main};
use rand::RngExt;
use sisl_core::rng::seeded;
use sisl_learner::flat_sac::{FlatBatch, FlatSac, FlatSettings, FlatShape};
use sisl_nets::{ImpNetConfig, KlCoefficient, RndConfig, TwinQ};

const SHAPE: FlatShape = FlatShape { state: 4, action: 2, tasks: 1 };
const BATCH: usize = 1024;

fn update(c: &mut Criterion) {
    sisl_nets::allocator::keep_tensor_memory();
    let mut g = c.benchmark_group("sac_update");
    g.sample_size(20);
    // One gradient shard per thread (as `run.threads` sets it) and the whole batch at once.
    let threads = rayon::current_num_threads();
    for (name, grad_shards) in [("maze2d_paper_sizes", threads), ("maze2d_paper_sizes_unsharded", 1)] {
        let device = Device::flex().autodiff();
        device.seed(0);
        let net = ImpNetConfig::default();
        let input = SHAPE.state + SHAPE.tasks + SHAPE.action;
        let settings = FlatSettings {
            gamma: 0.99,
            tau: 0.005,
            lr: 3e-4,
            extrinsic: 1.0,
            intrinsic: 0.0,
            bc: 0.0,
            bc_pre_tanh: false,
            grad_shards,
            noise_seed: 0,
        };
        let mut sac = FlatSac::new(
            net.init_policy(SHAPE.state, SHAPE.tasks, SHAPE.action, &device),
            TwinQ::new(input, &net.hidden, net.activation, &device),
            TwinQ::new(input, &net.hidden, net.activation, &device),
            RndConfig::default().init(SHAPE.state, SHAPE.tasks, SHAPE.tasks, &device),
            KlCoefficient::entropy(0.1, -(SHAPE.action as f64), 3e-4),
            settings,
        );
        let mut rng = seeded(0, 0);
        let width = 2 * SHAPE.state + SHAPE.action + 2;
        let rows: Vec<f32> = (0..BATCH * width).map(|_| rng.random_range(-1.0..1.0)).collect();
        let tasks = vec![0; BATCH];
        g.bench_function(name, |b| {
            b.iter(|| {
                let batch = FlatBatch::from_rows(&rows, &tasks, SHAPE, &device);
                sac.update(&batch, None)
            })
        });
    }
    g.finish();
}

/// The update's typical layer on its own: `[1024, 256] × [256, 256]`, to tell the backend's GEMM
/// rate apart from everything else in an update (2·1024·256·256 = 134 MFLOP per product).
fn layer_matmul(c: &mut Criterion) {
    let device = Device::flex();
    let x = burn::tensor::Tensor::<2>::random([BATCH, 256], burn::tensor::Distribution::Default, &device);
    let w = burn::tensor::Tensor::<2>::random([256, 256], burn::tensor::Distribution::Default, &device);
    let mut g = c.benchmark_group("sac_update");
    g.bench_function("layer_matmul_1024x256x256", |b| b.iter(|| x.clone().matmul(w.clone()).into_data()));
    g.finish();
}

criterion_group!(benches, update, layer_matmul);
criterion_main!(benches);

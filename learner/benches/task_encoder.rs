//! Criterion benchmark of the Set Transformer task encoder on one 8192-transition context (SiMPL's sizes: hidden 128, 32 inducing points, 4 heads; `[s, z, Σr, done, s']` rows of Maze2D, dim(e) = 6); threads via RAYON_NUM_THREADS.
#![allow(clippy::unwrap_used)] // a failed unwrap is a failed test (or benchmark)

use burn::tensor::{Device, Tensor, TensorData};
use criterion::{Criterion, criterion_group, criterion_main};
use rand::RngExt;
use sisl_core::rng::seeded;
use sisl_nets::TaskEncoderConfig;

const CONTEXT: usize = 8192;
/// s (4) + z (10) + Σr + done + s' (4).
const WIDTH: usize = 20;
const E_DIM: usize = 6;

fn context(device: &Device) -> Tensor<3> {
    let mut rng = seeded(0, 0);
    let rows: Vec<f32> = (0..CONTEXT * WIDTH).map(|_| rng.random_range(-1.0..1.0)).collect();
    Tensor::from_data(TensorData::new(rows, [1, CONTEXT, WIDTH]), device)
}

/// What an actor's latent costs: the posterior of one task from its full context, no autodiff.
fn encode(c: &mut Criterion) {
    sisl_nets::allocator::keep_tensor_memory();
    let device = Device::flex();
    device.seed(0);
    let encoder = TaskEncoderConfig::default().init(WIDTH, E_DIM, &device);
    let set = context(&device);
    let mut g = c.benchmark_group("task_encoder");
    g.sample_size(20);
    g.bench_function("encode_8192", |b| b.iter(|| encoder.forward(set.clone()).mean.into_data()));
    g.finish();
}

/// What training through the encoder costs: forward with autodiff and the backward pass.
fn encode_backward(c: &mut Criterion) {
    sisl_nets::allocator::keep_tensor_memory();
    let device = Device::flex().autodiff();
    device.seed(0);
    let encoder = TaskEncoderConfig::default().init(WIDTH, E_DIM, &device);
    let set = context(&device);
    let mut g = c.benchmark_group("task_encoder");
    g.sample_size(20);
    g.bench_function("encode_backward_8192", |b| {
        b.iter(|| {
            let q = encoder.forward(set.clone());
            (q.mean.sum() + q.log_std.sum()).backward()
        })
    });
    g.finish();
}

criterion_group!(benches, encode, encode_backward);
criterion_main!(benches);

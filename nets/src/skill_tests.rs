//! Tests of the skill model: shapes, learning on synthetic data, weights round trip and layout checks.

use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::Device;

use super::*;
use crate::weights;

/// Eq. 1 as the paper writes it, λ_kld_l = 5e-4.
const SUM: SkillObjective = SkillObjective { kl_weight: 5e-4, reduction: LossReduction::Sum };

fn config() -> SkillModelConfig {
    SkillModelConfig { decoder_hidden: vec![32; 2], prior_hidden: vec![32; 2], encoder_hidden: 32, ..SkillModelConfig::default() }
        .for_dims(4, 2)
}

/// Windows whose actions are a fixed function of the states plus a per-window offset (the "skill").
fn synthetic_batch(cfg: &SkillModelConfig, n: usize, seed: usize, device: &Device) -> SkillBatch {
    let (h, s) = (cfg.horizon, cfg.state_dim);
    let mut states = Vec::with_capacity(n * h * s);
    let mut actions = Vec::with_capacity(n * h * 2);
    for w in 0..n {
        let skill = ((w * 7 + seed * 13) % 5) as f32 / 2.5 - 1.0;
        for t in 0..h {
            let x = ((w * 31 + t * 17 + seed) % 29) as f32 / 29.0;
            states.extend_from_slice(&[x, 1.0 - x, skill, t as f32 / h as f32]);
            actions.extend_from_slice(&[(0.5 * x + skill).tanh(), (skill - x).tanh()]);
        }
    }
    SkillBatch::from_windows(states, actions, cfg, device)
}

#[test]
fn shapes_follow_the_config() {
    let device = Device::flex();
    let cfg = config();
    let m = cfg.init(&device);
    let b = synthetic_batch(&cfg, 3, 0, &device);
    let q = m.encode(b.states.clone(), b.actions.clone());
    assert_eq!(q.mean.dims(), [3, 10]);
    assert_eq!(m.decode_window(b.states.clone(), q.mean.clone()).dims(), [3, 10, 2]);
    assert_eq!(m.prior(b.states.narrow(1, 0, 1).reshape([3, 4])).log_std.dims(), [3, 10]);
    let lq: Vec<f32> = q.log_std.into_data().try_to_vec().unwrap();
    assert!(lq.iter().all(|v| (-10.0..=2.0).contains(v)));
}

#[test]
fn loss_decreases_on_synthetic_windows() {
    loss_decreases_on(Device::flex().autodiff());
}

/// The same training on the GPU device (`--features wgpu`; run where a Vulkan, Metal or DX12
/// adapter exists — a software one such as Mesa's lavapipe does).
#[cfg(feature = "wgpu")]
#[test]
fn loss_decreases_on_the_wgpu_device() {
    loss_decreases_on(crate::DeviceKind::Wgpu.training());
}

fn loss_decreases_on(device: Device) {
    device.seed(1);
    let cfg = config();
    let mut m = cfg.init(&device);
    let mut optim = AdamConfig::new().init();
    // The unit-variance NLL has a floor of ½·H·A·ln 2π; what can be learned is above it.
    let floor = 0.5 * (cfg.horizon * cfg.action_dim) as f32 * (2.0 * std::f32::consts::PI).ln();
    let held_out = synthetic_batch(&cfg, 64, 999, &device);
    let first_mse = m.reconstruction_mse(&held_out).into_scalar::<f32>();
    let first = m.loss(&synthetic_batch(&cfg, 64, 0, &device), SUM);
    let (first_total, first_recon) = (first.total.into_scalar::<f32>(), first.recon.into_scalar::<f32>() - floor);
    let mut last = (0.0, 0.0);
    for step in 0..300 {
        let loss = m.loss(&synthetic_batch(&cfg, 64, step, &device), SUM);
        last = (loss.total.clone().into_scalar::<f32>(), loss.recon.clone().into_scalar::<f32>() - floor);
        let grads = GradientsParams::from_grads(loss.total.backward(), &m);
        m = optim.step(1e-3, m, grads);
    }
    let last_mse = m.reconstruction_mse(&held_out).into_scalar::<f32>();
    assert!(last.0 < first_total, "total {first_total} -> {}", last.0);
    assert!(last.1 < first_recon * 0.3, "recon above its floor {first_recon} -> {}", last.1);
    assert!(last_mse < first_mse * 0.3, "held-out mse {first_mse} -> {last_mse}");
}

#[test]
fn the_mean_reduction_averages_the_nll_per_action_element_and_kl_q_per_z_dimension() {
    let device = Device::flex();
    device.seed(4);
    let cfg = config();
    let m = cfg.init(&device);
    let b = synthetic_batch(&cfg, 16, 3, &device);
    let eps = Tensor::random([16, cfg.z_dim], Distribution::Normal(0.0, 1.0), &device);
    let mean = SkillObjective { reduction: LossReduction::Mean, ..SUM };
    let (s, m) = (m.loss_with_noise(&b, SUM, eps.clone()), m.loss_with_noise(&b, mean, eps));
    let v = |t: Tensor<1>| t.into_scalar::<f32>() as f64;
    let (elements, dims) = ((cfg.horizon * cfg.action_dim) as f64, cfg.z_dim as f64);
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-5 * b.abs().max(1.0);
    assert!(close(v(m.recon.clone()) * elements, v(s.recon.clone())), "recon");
    assert!(close(v(m.kl_q.clone()) * dims, v(s.kl_q.clone())), "kl_q");
    assert_eq!(v(m.kl_prior.clone()), v(s.kl_prior.clone()), "KL(⌊q⌋ ‖ p) is summed either way");
    let want = v(m.recon) + 5e-4 * v(m.kl_q) + v(m.kl_prior);
    assert!(close(v(m.total), want), "total");
}

#[test]
fn weights_round_trip_bit_identically() {
    let device = Device::flex();
    device.seed(2);
    let cfg = config();
    let a = cfg.init(&device);
    let bytes = weights::to_bytes(&a);
    device.seed(3);
    let fresh = cfg.init(&device);
    assert_ne!(fresh.probe_outputs(), a.probe_outputs(), "a fresh init differs");
    let b = weights::load_bytes(fresh, &bytes).unwrap();
    let (pa, pb) = (a.probe_outputs(), b.probe_outputs());
    assert_eq!(pa.len(), 8 * 2 + 8 * 10);
    assert!(pa.iter().zip(&pb).all(|(x, y)| x.to_bits() == y.to_bits()));
}

#[test]
fn weights_of_another_shape_are_refused() {
    let device = Device::flex();
    let bytes = weights::to_bytes(&config().init(&device));
    let other = SkillModelConfig { z_dim: 8, ..config() };
    let err = weights::load_bytes(other.init(&device), &bytes).unwrap_err();
    assert!(matches!(err, crate::NetsError::Layout(_)), "{err}");
    let err = weights::load_bytes(config().init(&device), b"garbage").unwrap_err();
    assert!(matches!(err, crate::NetsError::Unreadable(_)), "{err}");
}

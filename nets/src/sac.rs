//! The pieces of KL-regularised SAC (SPEC §1): the clipped KL of the TD target, the increase-only learned coefficients, and Polyak averaging of target networks.

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::tensor::Tensor;
use serde::{Deserialize, Serialize};

/// `KL` with its value clipped at `clip` and its gradient scaled by the same factor
/// (SiMPL's `clipped_kl`: `kl · (min(kl, clip) / kl)` with the factor detached).
///
/// # Shapes
/// `[n, 1] → [n, 1]`
pub fn clipped_kl(kl: Tensor<2>, clip: f64) -> Tensor<2> {
    let k = kl.clone().detach();
    let scale = k.clone().clamp(0.0, clip) / k.clamp_min(1e-12);
    kl * scale
}

/// A coefficient λ = softplus(p) learned toward a target KL with loss `λ · (target − KL)`, whose
/// gradient is clamped to ≤ 0 so that λ can only grow (SiMPL's `LearnableKLReg` with
/// `allow_decrease=False`). A scalar, so it carries its own Adam. [`KlCoefficient::entropy`]
/// makes the two-sided version SAC's temperature α needs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct KlCoefficient {
    /// The pre-softplus parameter p.
    pub param: f64,
    pub target: f64,
    pub lr: f64,
    /// False for the KL coefficients (λ only grows); true for an entropy temperature.
    #[serde(default)]
    pub two_sided: bool,
    m: f64,
    v: f64,
    t: u64,
}

fn softplus(x: f64) -> f64 {
    if x > 30.0 { x } else { x.exp().ln_1p() }
}

fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

impl KlCoefficient {
    /// λ starts at `init` (> 0).
    pub fn new(init: f64, target: f64, lr: f64) -> Self {
        KlCoefficient { param: init.exp_m1().ln(), target, lr, two_sided: false, m: 0.0, v: 0.0, t: 0 }
    }

    /// SAC's entropy temperature α toward `target_entropy`, free to grow and shrink: fed the batch's
    /// mean log π(a|s) as the measured "KL", its loss `α·(−H_target − log π)` is SAC's
    /// `−α·(log π + H_target)`.
    pub fn entropy(init: f64, target_entropy: f64, lr: f64) -> Self {
        KlCoefficient { two_sided: true, ..KlCoefficient::new(init, -target_entropy, lr) }
    }

    /// The current λ.
    pub fn value(&self) -> f64 {
        softplus(self.param)
    }

    /// One Adam step on `λ · (target − kl)` for the batch's mean KL; returns the new λ.
    pub fn update(&mut self, kl: f64) -> f64 {
        let grad = sigmoid(self.param) * (self.target - kl);
        let grad = if self.two_sided { grad } else { grad.min(0.0) };
        let (b1, b2, eps) = (0.9, 0.999, 1e-8);
        self.t += 1;
        self.m = b1 * self.m + (1.0 - b1) * grad;
        self.v = b2 * self.v + (1.0 - b2) * grad * grad;
        let m_hat = self.m / (1.0 - b1.powi(self.t as i32));
        let v_hat = self.v / (1.0 - b2.powi(self.t as i32));
        self.param -= self.lr * m_hat / (v_hat.sqrt() + eps);
        self.value()
    }
}

struct Collect {
    values: Vec<Tensor<1>>,
}

impl ModuleVisitor for Collect {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let t = param.val().detach();
        let n = t.shape().num_elements();
        self.values.push(t.reshape([n]));
    }
}

struct Blend {
    values: std::vec::IntoIter<Tensor<1>>,
    tau: f64,
}

impl ModuleMapper for Blend {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let online = self.values.next().expect("target and online networks have the same parameters");
        let tau = self.tau;
        param.map(|t| {
            let shape = t.shape();
            (t.detach().mul_scalar(1.0 - tau) + online.reshape(shape).mul_scalar(tau)).detach()
        })
    }
}

/// `target ← (1 − τ)·target + τ·online`, parameter by parameter; the result tracks no gradients.
pub fn polyak<M: Module>(target: M, online: &M, tau: f64) -> M {
    let mut collect = Collect { values: Vec::new() };
    online.visit(&mut collect);
    target.map(&mut Blend { values: collect.values.into_iter(), tau }).no_grad()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mlp::{Activation, Mlp};
    use burn::tensor::{Device, TensorData};

    #[test]
    fn clipped_kl_clips_the_value_and_scales_the_gradient() {
        let device = Device::flex().autodiff();
        let kl = Tensor::<2>::from_data(TensorData::new(vec![2.0f32, 10.0], [2, 1]), &device).require_grad();
        let c = clipped_kl(kl.clone(), 5.0);
        assert_eq!(c.clone().into_data().try_to_vec::<f32>().unwrap(), vec![2.0, 5.0]);
        let grads = c.sum().backward();
        let g = kl.grad(&grads).unwrap().into_data().try_to_vec::<f32>().unwrap();
        // d/dkl of kl·s with s detached: 1 below the clip, 5/10 above it.
        assert!((g[0] - 1.0).abs() < 1e-6 && (g[1] - 0.5).abs() < 1e-6, "{g:?}");
    }

    #[test]
    fn the_coefficient_starts_at_its_init_and_only_grows() {
        let mut c = KlCoefficient::new(0.001, 1.0, 3e-4);
        assert!((c.value() - 0.001).abs() < 1e-12);
        // KL below target: the clamped gradient is 0, so λ stays.
        assert!((c.update(0.2) - 0.001).abs() < 1e-12);
        // KL above target: Adam's first step moves p by lr (the bias-corrected ratio is 1).
        let mut c = KlCoefficient::new(0.001, 1.0, 3e-4);
        let p0 = c.param;
        c.update(3.0);
        assert!((c.param - (p0 + 3e-4)).abs() < 1e-8, "{} vs {}", c.param, p0 + 3e-4);
        let grown = c.value();
        assert!(grown > 0.001);
        for _ in 0..100 {
            c.update(0.0);
        }
        assert!(c.value() >= grown);
    }

    #[test]
    fn the_entropy_temperature_moves_both_ways() {
        // Target entropy -2: log π = 3 (entropy -3, too low) raises α; log π = 0 lowers it.
        let mut a = KlCoefficient::entropy(0.1, -2.0, 1e-2);
        assert!((a.value() - 0.1).abs() < 1e-12);
        let up = (0..10).map(|_| a.update(3.0)).last().unwrap();
        assert!(up > 0.1, "{up}");
        let mut b = KlCoefficient::entropy(0.1, -2.0, 1e-2);
        let down = (0..10).map(|_| b.update(0.0)).last().unwrap();
        assert!(down < 0.1, "{down}");
    }

    #[test]
    fn polyak_blends_every_parameter() {
        let device = Device::flex();
        let online = Mlp::new(3, &[4], 2, Activation::Relu, &device);
        let target = Mlp::new(3, &[4], 2, Activation::Relu, &device);
        let flat = |m: &Mlp| {
            let mut c = Collect { values: Vec::new() };
            m.visit(&mut c);
            c.values.into_iter().flat_map(|t| t.into_data().try_to_vec::<f32>().unwrap()).collect::<Vec<f32>>()
        };
        let (o, t0) = (flat(&online), flat(&target));
        let blended = flat(&polyak(target, &online, 0.25));
        assert_eq!(blended.len(), o.len());
        for ((b, o), t) in blended.iter().zip(&o).zip(&t0) {
            assert!((b - (0.75 * t + 0.25 * o)).abs() < 1e-6);
        }
    }
}

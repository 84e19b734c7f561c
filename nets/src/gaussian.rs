//! Diagonal Gaussians on burn tensors: reparameterised sampling, log-prob, analytic KL, stop-gradient.

use burn::tensor::{Distribution, Tensor};

/// A batch of diagonal Gaussians.
///
/// # Shapes
/// `mean`, `log_std`: `[batch, dim]`
#[derive(Debug, Clone)]
pub struct DiagGaussian {
    pub mean: Tensor<2>,
    pub log_std: Tensor<2>,
}

const HALF_LN_2PI: f64 = 0.918_938_533_204_672_7;

/// A `[rows, cols]` tensor of standard-normal draws from `rng` (a trainer's own generator, so its
/// noise does not depend on what else in the process draws from the device's generator).
pub fn standard_normal(rng: &mut impl rand::Rng, [rows, cols]: [usize; 2], device: &burn::tensor::Device) -> Tensor<2> {
    use rand::RngExt;
    let v: Vec<f32> = (0..rows * cols).map(|_| rng.sample::<f32, _>(rand_distr::StandardNormal)).collect();
    Tensor::from_data(burn::tensor::TensorData::new(v, [rows, cols]), device)
}

impl DiagGaussian {
    pub fn new(mean: Tensor<2>, log_std: Tensor<2>) -> Self {
        DiagGaussian { mean, log_std }
    }

    /// The standard normal N(0, I) shaped like `like`.
    pub fn standard_like(like: &Tensor<2>) -> Self {
        DiagGaussian { mean: like.zeros_like(), log_std: like.zeros_like() }
    }

    pub fn std(&self) -> Tensor<2> {
        self.log_std.clone().exp()
    }

    /// `mean + std · ε`, ε ~ N(0, I): gradients flow to mean and log-std.
    pub fn rsample(&self) -> Tensor<2> {
        self.rsample_with(Tensor::random(self.mean.shape(), Distribution::Normal(0.0, 1.0), &self.mean.device()))
    }

    /// `mean + std · ε` for a given standard-normal `eps` shaped like the mean.
    pub fn rsample_with(&self, eps: Tensor<2>) -> Tensor<2> {
        self.mean.clone() + self.std() * eps
    }

    /// log-density of `x`, summed over dimensions. Shape `[batch, 1]`.
    pub fn log_prob(&self, x: Tensor<2>) -> Tensor<2> {
        let z = (x - self.mean.clone()) / self.std();
        (z.square().mul_scalar(-0.5) - self.log_std.clone()).sub_scalar(HALF_LN_2PI).sum_dim(1)
    }

    /// KL(self ‖ other), analytic, summed over dimensions. Shape `[batch, 1]`.
    pub fn kl(&self, other: &DiagGaussian) -> Tensor<2> {
        let var_ratio = (self.log_std.clone() - other.log_std.clone()).mul_scalar(2.0).exp();
        let mean_term = ((self.mean.clone() - other.mean.clone()) / other.std()).square();
        (var_ratio + mean_term - (self.log_std.clone() - other.log_std.clone()).mul_scalar(2.0)).sub_scalar(1.0).mul_scalar(0.5).sum_dim(1)
    }

    /// KL(self ‖ N(0, I)). Shape `[batch, 1]`.
    pub fn kl_standard(&self) -> Tensor<2> {
        self.kl(&DiagGaussian::standard_like(&self.mean))
    }

    /// The same distribution with gradients stopped (SPEC's ⌊q⌋).
    pub fn detach(&self) -> Self {
        DiagGaussian { mean: self.mean.clone().detach(), log_std: self.log_std.clone().detach() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::{Device, TensorData};

    fn t(rows: &[[f32; 2]]) -> Tensor<2> {
        let flat: Vec<f32> = rows.iter().flatten().copied().collect();
        Tensor::from_data(TensorData::new(flat, [rows.len(), 2]), &Device::flex())
    }

    fn values(x: Tensor<2>) -> Vec<f32> {
        x.into_data().try_to_vec::<f32>().unwrap()
    }

    #[test]
    fn log_prob_matches_hand_computation() {
        // N(1, 0.5²) at 2 and N(-1, 2²) at 0: -((2-1)/0.5)²/2 - ln 0.5 - ½ln2π  +  -((0+1)/2)²/2 - ln 2 - ½ln2π
        let g = DiagGaussian::new(t(&[[1.0, -1.0]]), t(&[[0.5f32.ln(), 2.0f32.ln()]]));
        let lp = values(g.log_prob(t(&[[2.0, 0.0]])))[0] as f64;
        let want = -2.0 - 0.5f64.ln() - 0.125 - 2.0f64.ln() - 2.0 * HALF_LN_2PI;
        assert!((lp - want).abs() < 1e-5, "{lp} vs {want}");
    }

    #[test]
    fn kl_matches_hand_computation() {
        // KL(N(0,1) ‖ N(1, 2²)) = ln 2 + (1 + 1)/(2·4) - ½ per dim; second dim: KL(N(2, 3²) ‖ N(2, 3²)) = 0
        let p = DiagGaussian::new(t(&[[0.0, 2.0]]), t(&[[0.0, 3.0f32.ln()]]));
        let q = DiagGaussian::new(t(&[[1.0, 2.0]]), t(&[[2.0f32.ln(), 3.0f32.ln()]]));
        let kl = values(p.kl(&q))[0] as f64;
        let want = 2.0f64.ln() + 2.0 / 8.0 - 0.5;
        assert!((kl - want).abs() < 1e-5, "{kl} vs {want}");
        // KL(N(1, 0.5²) ‖ N(0, 1)) = ½(0.25 + 1 - 1 - ln 0.25) per dim.
        let r = DiagGaussian::new(t(&[[1.0, 1.0]]), t(&[[0.5f32.ln(), 0.5f32.ln()]]));
        let kl0 = values(r.kl_standard())[0] as f64;
        let want0 = 2.0 * 0.5 * (0.25 + 1.0 - 1.0 - 0.25f64.ln());
        assert!((kl0 - want0).abs() < 1e-5, "{kl0} vs {want0}");
    }

    #[test]
    fn rsample_has_the_right_moments() {
        let device = Device::flex();
        device.seed(3);
        let n = 20_000;
        let mean = Tensor::<2>::ones([n, 1], &device).mul_scalar(2.0);
        let log_std = Tensor::<2>::zeros([n, 1], &device).add_scalar(0.3f64.ln());
        let x = values(DiagGaussian::new(mean, log_std).rsample());
        let m = x.iter().map(|&v| v as f64).sum::<f64>() / n as f64;
        let s = (x.iter().map(|&v| (v as f64 - m).powi(2)).sum::<f64>() / n as f64).sqrt();
        assert!((m - 2.0).abs() < 0.01 && (s - 0.3).abs() < 0.01, "mean {m} std {s}");
    }

    #[test]
    fn detach_stops_gradients() {
        let device = Device::flex().autodiff();
        let mean = Tensor::<2>::zeros([1, 2], &device).require_grad();
        let log_std = Tensor::<2>::zeros([1, 2], &device).require_grad();
        let g = DiagGaussian::new(mean.clone(), log_std.clone());
        let other = DiagGaussian::new(Tensor::ones([1, 2], &device), Tensor::zeros([1, 2], &device));
        let grads = g.detach().kl(&other).sum().backward();
        assert!(mean.grad(&grads).is_none());
        let grads = g.kl(&other).sum().backward();
        assert!(mean.grad(&grads).is_some());
    }
}

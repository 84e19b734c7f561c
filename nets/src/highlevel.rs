//! The high-level policy π_h(z | s, e): a Gaussian residual on the frozen skill prior (SiMPL's `PriorResidualNormalMLPPolicy`, SPEC §1).

use burn::module::Module;
use burn::tensor::activation::softplus;
use burn::tensor::{Device, Tensor};
use serde::{Deserialize, Serialize};

use crate::gaussian::DiagGaussian;
use crate::mlp::{Activation, Mlp, layers_label};

/// Sizes of π_h and Q_h; the defaults are the paper's Maze2D values (Table 8).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HighLevelNetConfig {
    /// Hidden layers of π_h and of each Q_h.
    pub hidden: Vec<usize>,
    /// dim(e), the task latent.
    pub e_dim: usize,
    /// After every hidden layer of π_h and Q_h (the release and SiMPL: ReLU).
    pub activation: Activation,
}

impl Default for HighLevelNetConfig {
    fn default() -> Self {
        HighLevelNetConfig { hidden: vec![256; 4], e_dim: 6, activation: Activation::Relu }
    }
}

impl HighLevelNetConfig {
    /// The π_h layout string for `state_dim` and `z_dim` (a service attribute).
    pub fn policy_layout(&self, state_dim: usize, z_dim: usize) -> String {
        format!("policy/s{state_dim}/e{}/z{z_dim}/h{}", self.e_dim, layers_label(&self.hidden))
    }

    pub fn init_policy(&self, state_dim: usize, z_dim: usize, device: &Device) -> HighPolicy {
        HighPolicy { mlp: Mlp::new(state_dim + self.e_dim, &self.hidden, 2 * z_dim, self.activation, device), z_dim }
    }
}

/// `mean = prior mean + MLP mean`, `std = 0.001 + softplus(softplus⁻¹(prior std) + MLP out)`; no tanh.
#[derive(Module, Debug)]
pub struct HighPolicy {
    mlp: Mlp,
    #[module(skip)]
    z_dim: usize,
}

/// softplus⁻¹(y) = ln(eʸ − 1), computed stably as y + ln(1 − e⁻ʸ).
pub fn inverse_softplus<const D: usize>(y: Tensor<D>) -> Tensor<D> {
    y.clone() + y.neg().exp().neg().add_scalar(1.0).log()
}

impl HighPolicy {
    /// π_h(· | s, e) given the skill prior p(· | s) (which the caller keeps frozen).
    ///
    /// # Shapes
    /// `state_e`: `[n, state_dim + e_dim]`; `prior`: `[n, z_dim]` → `[n, z_dim]`
    pub fn forward(&self, state_e: Tensor<2>, prior: &DiagGaussian) -> DiagGaussian {
        let out = self.mlp.forward(state_e);
        let z = self.z_dim;
        let res_mean = out.clone().narrow(1, 0, z);
        let res_scale = out.narrow(1, z, z);
        let std = softplus(inverse_softplus(prior.std()) + res_scale, 1.0).add_scalar(0.001);
        DiagGaussian::new(prior.mean.clone() + res_mean, std.log())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::TensorData;

    #[test]
    fn inverse_softplus_inverts_softplus() {
        let device = Device::flex();
        let y = Tensor::<1>::from_data(TensorData::new(vec![1e-3f32, 0.5, 1.0, 4.0, 20.0], [5]), &device);
        let back = softplus(inverse_softplus(y.clone()), 1.0);
        let (a, b) = (y.into_data().try_to_vec::<f32>().unwrap(), back.into_data().try_to_vec::<f32>().unwrap());
        for (x, z) in a.iter().zip(&b) {
            assert!((x - z).abs() < 1e-4 * x.max(1.0), "{x} vs {z}");
        }
    }

    #[test]
    fn a_zero_residual_gives_the_prior_plus_the_std_floor() {
        let device = Device::flex();
        let cfg = HighLevelNetConfig { hidden: vec![8], e_dim: 2, ..HighLevelNetConfig::default() };
        let pi = cfg.init_policy(3, 4, &device);
        // Zero every weight: the residual vanishes.
        struct Zero;
        impl burn::module::ModuleMapper for Zero {
            fn map_float<const D: usize>(&mut self, p: burn::module::Param<Tensor<D>>) -> burn::module::Param<Tensor<D>> {
                p.map(|t| t.zeros_like())
            }
        }
        let pi = pi.map(&mut Zero);
        let prior = DiagGaussian::new(Tensor::ones([2, 4], &device), Tensor::zeros([2, 4], &device).add_scalar(0.5f64.ln()));
        let g = pi.forward(Tensor::zeros([2, 5], &device), &prior);
        let mean = g.mean.into_data().try_to_vec::<f32>().unwrap();
        let std = g.log_std.exp().into_data().try_to_vec::<f32>().unwrap();
        assert!(mean.iter().all(|&m| (m - 1.0).abs() < 1e-6));
        assert!(std.iter().all(|&s| (s - 0.501).abs() < 1e-5), "{std:?}");
    }
}

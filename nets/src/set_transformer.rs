//! The task encoder q_e(e | c): a Set Transformer (ISAB → ISAB → PMA → MLP) over a task's high-level transitions (SiMPL's `SetTransformerEncoder`, SPEC §1).

use burn::module::{Module, Param};
use burn::nn::{Linear, LinearConfig};
use burn::tensor::activation::{relu, softmax, softplus};
use burn::tensor::{Device, Distribution, Tensor};
use serde::{Deserialize, Serialize};

use crate::gaussian::DiagGaussian;
use crate::mlp::{Activation, Mlp};

/// Sizes of the task encoder; the defaults are SiMPL's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TaskEncoderConfig {
    pub hidden: usize,
    pub inducing_points: usize,
    pub heads: usize,
    /// After the head MLP's hidden layers (the release and SiMPL: ReLU).
    pub activation: Activation,
}

impl Default for TaskEncoderConfig {
    fn default() -> Self {
        TaskEncoderConfig { hidden: 128, inducing_points: 32, heads: 4, activation: Activation::Relu }
    }
}

impl TaskEncoderConfig {
    /// An encoder of `input`-wide set elements into a Gaussian over `e_dim`.
    pub fn init(&self, input: usize, e_dim: usize, device: &Device) -> TaskEncoder {
        let h = self.hidden;
        TaskEncoder {
            isab1: Isab::new(input, h, self.heads, self.inducing_points, device),
            isab2: Isab::new(h, h, self.heads, self.inducing_points, device),
            pma: Pma::new(h, self.heads, device),
            head: Mlp::new(h, &[h, h], 2 * e_dim, self.activation, device),
            e_dim,
        }
    }
}

/// Multi-head attention block: `O = Q' + softmax(Q'K'ᵀ/√d)V'`, then `O + relu(fc_o(O))` (no layer norm).
#[derive(Module, Debug)]
struct Mab {
    fc_q: Linear,
    fc_k: Linear,
    fc_v: Linear,
    fc_o: Linear,
    #[module(skip)]
    heads: usize,
    #[module(skip)]
    dim: usize,
}

impl Mab {
    fn new(dim_q: usize, dim_k: usize, dim: usize, heads: usize, device: &Device) -> Self {
        Mab {
            fc_q: LinearConfig::new(dim_q, dim).init(device),
            fc_k: LinearConfig::new(dim_k, dim).init(device),
            fc_v: LinearConfig::new(dim_k, dim).init(device),
            fc_o: LinearConfig::new(dim, dim).init(device),
            heads,
            dim,
        }
    }

    fn split(&self, x: Tensor<3>) -> Tensor<3> {
        let [b, n, d] = x.dims();
        x.reshape([b, n, self.heads, d / self.heads]).swap_dims(1, 2).reshape([b * self.heads, n, d / self.heads])
    }

    fn merge(&self, x: Tensor<3>, b: usize) -> Tensor<3> {
        let [_, n, dh] = x.dims();
        x.reshape([b, self.heads, n, dh]).swap_dims(1, 2).reshape([b, n, self.dim])
    }

    /// # Shapes
    /// `q`: `[b, n, dim_q]`, `k`: `[b, m, dim_k]` → `[b, n, dim]`
    fn forward(&self, q: Tensor<3>, k: Tensor<3>) -> Tensor<3> {
        let b = q.dims()[0];
        let q = self.split(self.fc_q.forward(q));
        let v = self.split(self.fc_v.forward(k.clone()));
        let k = self.split(self.fc_k.forward(k));
        // SiMPL (from juho-lee/set_transformer) scales by √dim, not by the per-head width.
        let a = softmax(q.clone().matmul(k.swap_dims(1, 2)).div_scalar((self.dim as f64).sqrt()), 2);
        let o = self.merge(q + a.matmul(v), b);
        o.clone() + relu(self.fc_o.forward(o))
    }
}

fn learned_points(count: usize, dim: usize, device: &Device) -> Param<Tensor<3>> {
    let bound = (6.0 / (count + dim) as f64).sqrt();
    Param::from_tensor(Tensor::random([1, count, dim], Distribution::Uniform(-bound, bound), device))
}

/// Induced set attention: `MAB(X, MAB(I, X))` with learned inducing points I.
#[derive(Module, Debug)]
struct Isab {
    inducing: Param<Tensor<3>>,
    mab0: Mab,
    mab1: Mab,
}

impl Isab {
    fn new(input: usize, dim: usize, heads: usize, points: usize, device: &Device) -> Self {
        Isab {
            inducing: learned_points(points, dim, device),
            mab0: Mab::new(dim, input, dim, heads, device),
            mab1: Mab::new(input, dim, dim, heads, device),
        }
    }

    fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        let b = x.dims()[0];
        let h = self.mab0.forward(self.inducing.val().repeat_dim(0, b), x.clone());
        self.mab1.forward(x, h)
    }
}

/// Pooling by attention with one learned seed: `MAB(S, X)`.
#[derive(Module, Debug)]
struct Pma {
    seed: Param<Tensor<3>>,
    mab: Mab,
}

impl Pma {
    fn new(dim: usize, heads: usize, device: &Device) -> Self {
        Pma { seed: learned_points(1, dim, device), mab: Mab::new(dim, dim, dim, heads, device) }
    }

    fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        let b = x.dims()[0];
        self.mab.forward(self.seed.val().repeat_dim(0, b), x)
    }
}

/// q_e(e | c): mean and `std = 0.001 + softplus(softplus⁻¹(1) + out)`; its prior is N(0, I).
#[derive(Module, Debug)]
pub struct TaskEncoder {
    isab1: Isab,
    isab2: Isab,
    pma: Pma,
    head: Mlp,
    #[module(skip)]
    e_dim: usize,
}

/// softplus⁻¹(1) = ln(e − 1).
const INV_SOFTPLUS_ONE: f64 = 0.541_324_854_612_918_1;

impl TaskEncoder {
    /// One posterior per set.
    ///
    /// # Shapes
    /// `sets`: `[tasks, elements, input]` → `[tasks, e_dim]`
    pub fn forward(&self, sets: Tensor<3>) -> DiagGaussian {
        let b = sets.dims()[0];
        let pooled = self.pma.forward(self.isab2.forward(self.isab1.forward(sets)));
        let out = self.head.forward(pooled.reshape([b, self.head_input()]));
        let mean = out.clone().narrow(1, 0, self.e_dim);
        let std = softplus(out.narrow(1, self.e_dim, self.e_dim).add_scalar(INV_SOFTPLUS_ONE), 1.0).add_scalar(0.001);
        DiagGaussian::new(mean, std.log())
    }

    fn head_input(&self) -> usize {
        self.pma.mab.dim
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::TensorData;

    #[test]
    fn the_posterior_does_not_depend_on_the_order_of_the_set() {
        let device = Device::flex();
        device.seed(1);
        let enc = TaskEncoderConfig { hidden: 16, inducing_points: 4, heads: 4, ..TaskEncoderConfig::default() }.init(5, 3, &device);
        let rows: Vec<f32> = (0..6 * 5).map(|i| ((i * 7 % 11) as f32) / 11.0).collect();
        let mut reversed = Vec::new();
        for r in (0..6).rev() {
            reversed.extend_from_slice(&rows[r * 5..(r + 1) * 5]);
        }
        let a = enc.forward(Tensor::from_data(TensorData::new(rows, [1, 6, 5]), &device));
        let b = enc.forward(Tensor::from_data(TensorData::new(reversed, [1, 6, 5]), &device));
        let (ma, mb) = (a.mean.into_data().try_to_vec::<f32>().unwrap(), b.mean.into_data().try_to_vec::<f32>().unwrap());
        assert_eq!(ma.len(), 3);
        for (x, y) in ma.iter().zip(&mb) {
            assert!((x - y).abs() < 1e-5, "{ma:?} vs {mb:?}");
        }
        let std = a.log_std.exp().into_data().try_to_vec::<f32>().unwrap();
        assert!(std.iter().all(|&s| s > 0.001));
    }
}

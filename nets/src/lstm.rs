//! A single-layer LSTM that returns its last hidden state, with the input projection of all steps done in one matmul.
//!
//! burn's `Lstm` runs eight matmuls and writes the whole output sequence each step; the skill
//! encoder needs only the last state, so this one does one recurrent matmul per step, with the
//! gate nonlinearities built on `exp` (burn's CPU tanh is ~15 ns an element). Gate order and equations are the standard ones:
//! i, f, g, o = σ, σ, tanh, σ of (W_ih x + b + W_hh h); c' = f·c + i·g; h' = o·tanh(c').

use burn::module::Module;
use burn::nn::{Linear, LinearConfig};
use burn::tensor::{Device, Tensor};

/// σ(x) = 1 / (1 + e^{−x}), through `exp`: burn's CPU `sigmoid` and `tanh` cost 2× and 6× an `exp` here.
/// For x → −∞, e^{−x} overflows to ∞ and σ correctly goes to 0.
fn sigmoid<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    x.neg().exp().add_scalar(1.0).recip()
}

/// tanh(x) = 2σ(2x) − 1.
fn tanh<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    sigmoid(x.mul_scalar(2.0)).mul_scalar(2.0).sub_scalar(1.0)
}

/// LSTM returning the final hidden state.
#[derive(Module, Debug)]
pub struct LastStateLstm {
    input: Linear,
    recurrent: Linear,
    hidden: usize,
}

impl LastStateLstm {
    pub fn new(input: usize, hidden: usize, device: &Device) -> Self {
        LastStateLstm {
            input: LinearConfig::new(input, 4 * hidden).init(device),
            recurrent: LinearConfig::new(hidden, 4 * hidden).with_bias(false).init(device),
            hidden,
        }
    }

    /// # Shapes
    /// `[batch, steps, input] → [batch, hidden]`
    pub fn forward(&self, x: Tensor<3>) -> Tensor<2> {
        let [b, steps, d] = x.dims();
        let n = self.hidden;
        let projected = self.input.forward(x.reshape([b * steps, d])).reshape([b, steps, 4 * n]);
        let device = projected.device();
        let mut h = Tensor::<2>::zeros([b, n], &device);
        let mut c = Tensor::<2>::zeros([b, n], &device);
        for t in 0..steps {
            let gates = projected.clone().narrow(1, t, 1).reshape([b, 4 * n]) + self.recurrent.forward(h);
            let i = sigmoid(gates.clone().narrow(1, 0, n));
            let f = sigmoid(gates.clone().narrow(1, n, n));
            let g = tanh(gates.clone().narrow(1, 2 * n, n));
            let o = sigmoid(gates.narrow(1, 3 * n, n));
            c = f * c + i * g;
            h = o * tanh(c.clone());
        }
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::TensorData;

    #[test]
    fn one_step_matches_the_equations() {
        let device = Device::flex();
        let lstm = LastStateLstm::new(2, 1, &device);
        let x = Tensor::<3>::from_data(TensorData::new(vec![0.5f32, -1.0], [1, 1, 2]), &device);
        let h = lstm.forward(x.clone()).into_scalar::<f32>() as f64;
        // With h0 = c0 = 0 the recurrent term vanishes: gates = W_ih x + b.
        let pre: Vec<f32> = lstm.input.forward(x.clone().reshape([1, 2])).into_data().try_to_vec().unwrap();
        let s = |v: f32| 1.0 / (1.0 + (-(v as f64)).exp());
        assert!((sigmoid(x.clone()).into_data().try_to_vec::<f32>().unwrap()[1] as f64 - s(-1.0)).abs() < 1e-6);
        assert!((tanh(x.clone()).into_data().try_to_vec::<f32>().unwrap()[0] as f64 - 0.5f64.tanh()).abs() < 1e-6);
        let c = s(pre[0]) * (pre[2] as f64).tanh();
        let want = s(pre[3]) * c.tanh();
        assert!((h - want).abs() < 1e-6, "{h} vs {want}");
    }
}

//! A single-layer LSTM over a sequence given step by step, returning its last hidden state.
//!
//! burn's `Lstm` runs eight matmuls and writes the whole output sequence each step; the skill
//! encoder needs only the last state, so this one does one input and one recurrent matmul per
//! step, the gates and state update fused into one op on the flex device (`lstm_cell`) and
//! composed from burn's ops elsewhere (nonlinearities built on `exp`: burn's CPU tanh is ~15 ns an
//! element). The steps come as separate `[batch, input]` tensors rather than slices of one `[batch, steps, ·]`
//! tensor: burn-autodiff's slice backward zero-fills the whole parent for every slice, which for
//! the input projection of 10 steps was 10 zeroed and re-added `[128, 10, 512]` tensors per update.
//! Gate order and equations are the standard ones:
//! i, f, g, o = σ, σ, tanh, σ of (W_ih x + b + W_hh h); c' = f·c + i·g; h' = o·tanh(c').

use crate::lstm_cell::{fused_cell_available, lstm_cell};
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
    /// each step `[batch, input]` → `[batch, hidden]`; h₀ = c₀ = 0. Panics on an empty sequence.
    pub fn forward(&self, steps: impl IntoIterator<Item = Tensor<2>>) -> Tensor<2> {
        let mut steps = steps.into_iter().peekable();
        let first = steps.peek().expect("an LSTM sequence has at least one step");
        if fused_cell_available(&first.device(), first.dtype()) { self.forward_fused(steps) } else { self.forward_composed(steps) }
    }

    /// The steps through the fused cell, the state carried as one `[h c]` tensor.
    fn forward_fused(&self, steps: impl Iterator<Item = Tensor<2>>) -> Tensor<2> {
        let n = self.hidden;
        let mut state: Option<Tensor<2>> = None;
        for x in steps {
            let projected = self.input.forward(x);
            // With h = c = 0 the recurrent term vanishes: the first step skips it.
            let (gates, prev) = match state {
                Some(s) => (projected + self.recurrent.forward(s.clone().narrow(1, 0, n)), s),
                None => {
                    let zeros = Tensor::zeros([projected.dims()[0], 2 * n], &projected.device());
                    (projected, zeros)
                }
            };
            state = Some(lstm_cell(gates, prev));
        }
        state.expect("an LSTM sequence has at least one step").narrow(1, 0, n)
    }

    /// The steps composed from burn's tensor ops (devices the fused cell does not serve).
    fn forward_composed(&self, steps: impl Iterator<Item = Tensor<2>>) -> Tensor<2> {
        let n = self.hidden;
        let mut state: Option<(Tensor<2>, Tensor<2>)> = None;
        for x in steps {
            let projected = self.input.forward(x);
            // With h = c = 0 the recurrent term and f·c vanish: the first step skips them.
            let gates = match &state {
                Some((h, _)) => projected + self.recurrent.forward(h.clone()),
                None => projected,
            };
            let i = sigmoid(gates.clone().narrow(1, 0, n));
            let g = tanh(gates.clone().narrow(1, 2 * n, n));
            let o = sigmoid(gates.clone().narrow(1, 3 * n, n));
            let c = match state {
                Some((_, c)) => sigmoid(gates.narrow(1, n, n)) * c + i * g,
                None => i * g,
            };
            state = Some((o * tanh(c.clone()), c));
        }
        state.expect("an LSTM sequence has at least one step").0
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
        let h = lstm.forward([x.clone().reshape([1, 2])]).into_scalar::<f32>() as f64;
        // With h0 = c0 = 0 the recurrent term vanishes: gates = W_ih x + b.
        let pre: Vec<f32> = lstm.input.forward(x.clone().reshape([1, 2])).into_data().try_to_vec().unwrap();
        let s = |v: f32| 1.0 / (1.0 + (-(v as f64)).exp());
        assert!((sigmoid(x.clone()).into_data().try_to_vec::<f32>().unwrap()[1] as f64 - s(-1.0)).abs() < 1e-6);
        assert!((tanh(x.clone()).into_data().try_to_vec::<f32>().unwrap()[0] as f64 - 0.5f64.tanh()).abs() < 1e-6);
        let c = s(pre[0]) * (pre[2] as f64).tanh();
        let want = s(pre[3]) * c.tanh();
        assert!((h - want).abs() < 1e-6, "{h} vs {want}");
    }

    #[test]
    fn three_steps_match_a_scalar_reference() {
        let device = Device::flex();
        let (d, n, b) = (3, 2, 2);
        let lstm = LastStateLstm::new(d, n, &device);
        let xs: Vec<Vec<f32>> = (0..3).map(|t| (0..b * d).map(|k| ((t * 7 + k * 3) % 11) as f32 / 5.0 - 1.0).collect()).collect();
        let steps = xs.iter().map(|x| Tensor::<2>::from_data(TensorData::new(x.clone(), [b, d]), &device));
        let got: Vec<f32> = lstm.forward(steps).into_data().try_to_vec().unwrap();
        // burn's Linear weight is [in, out]: out_j = Σ_i x_i w[i][j] + bias_j.
        let w_ih: Vec<f32> = lstm.input.weight.val().into_data().try_to_vec().unwrap();
        let bias: Vec<f32> = lstm.input.bias.as_ref().unwrap().val().into_data().try_to_vec().unwrap();
        let w_hh: Vec<f32> = lstm.recurrent.weight.val().into_data().try_to_vec().unwrap();
        let s = |v: f64| 1.0 / (1.0 + (-v).exp());
        for row in 0..b {
            let (mut h, mut c) = (vec![0.0f64; n], vec![0.0f64; n]);
            for x in &xs {
                let gate = |j: usize| {
                    let input: f64 = (0..d).map(|i| x[row * d + i] as f64 * w_ih[i * 4 * n + j] as f64).sum();
                    let recurrent: f64 = (0..n).map(|k| h[k] * w_hh[k * 4 * n + j] as f64).sum();
                    input + bias[j] as f64 + recurrent
                };
                let pre: Vec<f64> = (0..4 * n).map(gate).collect();
                for k in 0..n {
                    c[k] = s(pre[n + k]) * c[k] + s(pre[k]) * pre[2 * n + k].tanh();
                }
                h = (0..n).map(|k| s(pre[3 * n + k]) * c[k].tanh()).collect();
            }
            for k in 0..n {
                assert!((got[row * n + k] as f64 - h[k]).abs() < 1e-5, "row {row} unit {k}: {} vs {}", got[row * n + k], h[k]);
            }
        }
    }

    #[test]
    fn the_fused_steps_give_the_composed_outputs_and_weight_gradients() {
        let device = Device::flex().autodiff();
        let (d, n, b) = (3, 4, 5);
        let lstm = LastStateLstm::new(d, n, &device);
        let steps: Vec<Tensor<2>> = (0..4)
            .map(|t| {
                let x: Vec<f32> = (0..b * d).map(|k| ((t * 5 + k * 7) % 13) as f32 / 4.0 - 1.5).collect();
                Tensor::from_data(TensorData::new(x, [b, d]), &device)
            })
            .collect();
        let weights =
            Tensor::<2>::from_data(TensorData::new((0..b * n).map(|k| (k % 3) as f32 - 1.0).collect::<Vec<f32>>(), [b, n]), &device);
        let run = |out: Tensor<2>| {
            let grads = (out.clone() * weights.clone()).sum().backward();
            let g = |t: Tensor<2>| -> Vec<f32> { t.grad(&grads).unwrap().into_data().try_to_vec().unwrap() };
            let bias: Vec<f32> = lstm.input.bias.as_ref().unwrap().val().grad(&grads).unwrap().into_data().try_to_vec().unwrap();
            let out: Vec<f32> = out.into_data().try_to_vec().unwrap();
            [out, g(lstm.input.weight.val()), g(lstm.recurrent.weight.val()), bias]
        };
        let fused = run(lstm.forward_fused(steps.clone().into_iter()));
        let composed = run(lstm.forward_composed(steps.into_iter()));
        for (name, (a, c)) in ["output", "W_ih gradient", "W_hh gradient", "bias gradient"].iter().zip(fused.iter().zip(&composed)) {
            assert_eq!(a.len(), c.len());
            for (k, (x, y)) in a.iter().zip(c).enumerate() {
                assert!((x - y).abs() < 1e-5, "{name} [{k}]: fused {x} vs composed {y}");
            }
            assert!(a.iter().any(|v| v.abs() > 1e-4), "{name} is not all zero");
        }
    }
}

//! A multi-layer perceptron with ReLU or LeakyReLU(0.2) between layers, the body of π_l, p, π_h, Q, π_imp, R̂, RND and the task encoder's head.

use burn::module::Module;
use burn::nn::{Linear, LinearConfig};
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor};
use serde::{Deserialize, Serialize};

/// The negative slope of every hidden activation.
const NEGATIVE_SLOPE: f64 = 0.2;

/// LeakyReLU as `x + (1 − slope)·relu(−x)`, exact for x ≥ 0. burn-autodiff 0.22 has no LeakyReLU
/// of its own: its default builds one from a bool mask and `mask_where`, which flex runs one
/// element at a time forward and twice more (with zero-filled tensors) backward — 13 % of a skill
/// update on an AVX2 machine. `relu` is a single vectorised pass each way.
fn leaky_relu<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    x.clone() + relu(x.neg()).mul_scalar(1.0 - NEGATIVE_SLOPE)
}

/// The nonlinearity after every hidden layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    /// max(0, x): the authors' release and SiMPL for π_h, Q, π_imp, R̂, RND and the encoder's head.
    #[default]
    Relu,
    /// LeakyReLU(0.2): SPiRL's skill networks (and every network of sisl before #24).
    LeakyRelu,
}

impl Activation {
    fn apply<const D: usize>(self, x: Tensor<D>) -> Tensor<D> {
        match self {
            Activation::Relu => relu(x),
            Activation::LeakyRelu => leaky_relu(x),
        }
    }
}

/// Hidden sizes as `256-256-256`: the part of a layout string (a service attribute) that names an MLP.
pub fn layers_label(hidden: &[usize]) -> String {
    hidden.iter().map(usize::to_string).collect::<Vec<_>>().join("-")
}

/// `input → hidden[0] → … → output`, `activation` after every hidden layer, linear output.
#[derive(Module, Debug)]
pub struct Mlp {
    layers: Vec<Linear>,
    #[module(skip)]
    activation: Activation,
}

impl Mlp {
    pub fn new(input: usize, hidden: &[usize], output: usize, activation: Activation, device: &Device) -> Self {
        let dims: Vec<usize> = std::iter::once(input).chain(hidden.iter().copied()).chain(std::iter::once(output)).collect();
        let layers = dims.windows(2).map(|w| LinearConfig::new(w[0], w[1]).init(device)).collect();
        Mlp { layers, activation }
    }

    /// # Shapes
    /// `[batch, input] → [batch, output]`
    pub fn forward(&self, mut x: Tensor<2>) -> Tensor<2> {
        let last = self.layers.len() - 1;
        for (i, layer) in self.layers.iter().enumerate() {
            x = layer.forward(x);
            if i < last {
                x = self.activation.apply(x);
            }
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::TensorData;

    #[test]
    fn the_activation_is_the_one_named() {
        let device = Device::flex();
        device.seed(9);
        let relu_net = Mlp::new(3, &[16], 2, Activation::Relu, &device);
        let leaky_net = Mlp { layers: relu_net.layers.clone(), activation: Activation::LeakyRelu };
        let x = Tensor::<2>::from_data(TensorData::new(vec![1.0f32, -2.0, 0.5, -1.0, 3.0, -0.5], [2, 3]), &device);
        let hidden = relu_net.layers[0].forward(x.clone());
        let by_hand = |h: Tensor<2>| relu_net.layers[1].forward(h);
        let out = |t: Tensor<2>| t.into_data().try_to_vec::<f32>().unwrap();
        assert_eq!(out(relu_net.forward(x.clone())), out(by_hand(relu(hidden.clone()))));
        assert_eq!(out(leaky_net.forward(x.clone())), out(by_hand(leaky_relu(hidden))));
        assert_ne!(out(relu_net.forward(x.clone())), out(leaky_net.forward(x)), "some hidden unit is negative");
    }

    #[test]
    fn leaky_relu_has_the_values_and_slopes_of_leaky_relu() {
        let device = Device::flex().autodiff();
        let xs = vec![-3.0f32, -0.5, -1e-3, 0.0, 1e-3, 0.5, 7.25];
        let x = Tensor::<1>::from_data(TensorData::new(xs.clone(), [xs.len()]), &device).require_grad();
        let y = leaky_relu(x.clone());
        let grads = y.clone().sum().backward();
        let got: Vec<f32> = y.into_data().try_to_vec().unwrap();
        let slopes: Vec<f32> = x.grad(&grads).unwrap().into_data().try_to_vec().unwrap();
        for ((&x, y), g) in xs.iter().zip(got).zip(slopes) {
            // At 0 the slope is 1, as in burn's own LeakyReLU (which takes the slope only where x < 0).
            let (want, slope) = if x >= 0.0 { (x, 1.0) } else { (0.2 * x, 0.2) };
            assert!((y - want).abs() <= 1e-7 * x.abs().max(1.0), "leaky_relu({x}) = {y}, want {want}");
            assert!((g - slope).abs() < 1e-6, "slope at {x}: {g}, want {slope}");
            if x >= 0.0 {
                assert_eq!(y, x, "exact for x ≥ 0");
            }
        }
    }
}

//! A multi-layer perceptron with LeakyReLU(0.2) between layers, the body of π_l, p and later π_h, Q and R̂.

use burn::module::Module;
use burn::nn::{LeakyRelu, LeakyReluConfig, Linear, LinearConfig};
use burn::tensor::{Device, Tensor};

/// Hidden sizes as `256-256-256`: the part of a layout string (a service attribute) that names an MLP.
pub fn layers_label(hidden: &[usize]) -> String {
    hidden.iter().map(usize::to_string).collect::<Vec<_>>().join("-")
}

/// `input → hidden[0] → … → output`, LeakyReLU(0.2) after every hidden layer, linear output.
#[derive(Module, Debug)]
pub struct Mlp {
    layers: Vec<Linear>,
    act: LeakyRelu,
}

impl Mlp {
    pub fn new(input: usize, hidden: &[usize], output: usize, device: &Device) -> Self {
        let dims: Vec<usize> = std::iter::once(input).chain(hidden.iter().copied()).chain(std::iter::once(output)).collect();
        let layers = dims.windows(2).map(|w| LinearConfig::new(w[0], w[1]).init(device)).collect();
        Mlp { layers, act: LeakyReluConfig::new().with_negative_slope(0.2).init() }
    }

    /// # Shapes
    /// `[batch, input] → [batch, output]`
    pub fn forward(&self, mut x: Tensor<2>) -> Tensor<2> {
        let last = self.layers.len() - 1;
        for (i, layer) in self.layers.iter().enumerate() {
            x = layer.forward(x);
            if i < last {
                x = self.act.forward(x);
            }
        }
        x
    }
}

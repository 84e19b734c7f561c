//! Twin Q-functions Q(x, action) with the minimum of the pair, for π_h (on [s, e, z]) and later π_imp.

use burn::module::Module;
use burn::tensor::{Device, Tensor};

use crate::mlp::{Activation, Mlp};

/// Two independent MLP critics on the same input.
#[derive(Module, Debug)]
pub struct TwinQ {
    q1: Mlp,
    q2: Mlp,
}

impl TwinQ {
    pub fn new(input: usize, hidden: &[usize], activation: Activation, device: &Device) -> Self {
        TwinQ { q1: Mlp::new(input, hidden, 1, activation, device), q2: Mlp::new(input, hidden, 1, activation, device) }
    }

    /// Both estimates. # Shapes `[n, input] → ([n, 1], [n, 1])`
    pub fn forward(&self, x: Tensor<2>) -> (Tensor<2>, Tensor<2>) {
        (self.q1.forward(x.clone()), self.q2.forward(x))
    }

    /// min(Q1, Q2). # Shapes `[n, input] → [n, 1]`
    pub fn min(&self, x: Tensor<2>) -> Tensor<2> {
        let (a, b) = self.forward(x);
        a.min_pair(b)
    }
}

//! Which burn device the networks run on: a config value, `flex` (burn's pure-Rust CPU backend) by default, `ndarray` selectable.

use burn::tensor::Device;
use serde::{Deserialize, Serialize};

/// The compute device, as a config names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DeviceKind {
    /// burn's flex CPU backend (gemm + rayon): the maintained, faster CPU path.
    #[default]
    Flex,
    /// burn's ndarray CPU backend (deprecated upstream; kept for comparison).
    Ndarray,
}

impl DeviceKind {
    /// An inference device (no autodiff).
    pub fn inference(self) -> Device {
        match self {
            DeviceKind::Flex => Device::flex(),
            #[allow(deprecated)]
            DeviceKind::Ndarray => Device::ndarray(),
        }
    }

    /// A training device (autodiff on).
    pub fn training(self) -> Device {
        self.inference().autodiff()
    }
}

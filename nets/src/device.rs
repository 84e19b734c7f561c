//! Which burn device the networks run on: a config value, `flex` (burn's pure-Rust CPU backend) by default, `ndarray` selectable, `cuda` in builds with the GPU backend.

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
    /// The first NVIDIA GPU, through burn's CUDA backend: only in builds with the `cuda` feature
    /// (`cargo build --release --features cuda`); elsewhere a config naming it is rejected.
    Cuda,
}

impl DeviceKind {
    /// Whether this build can open the device; the message says how to get one that can.
    pub fn check_built(self) -> Result<(), String> {
        match self {
            DeviceKind::Cuda if !cfg!(feature = "cuda") => {
                Err("\"cuda\" needs a build with burn's CUDA backend: cargo build --release --features cuda".into())
            }
            _ => Ok(()),
        }
    }

    /// An inference device (no autodiff). Panics for a device this build lacks: configs are
    /// checked with [`DeviceKind::check_built`] when they are loaded.
    pub fn inference(self) -> Device {
        match self {
            DeviceKind::Flex => Device::flex(),
            #[allow(deprecated)]
            DeviceKind::Ndarray => Device::ndarray(),
            #[cfg(feature = "cuda")]
            DeviceKind::Cuda => Device::cuda(0),
            #[cfg(not(feature = "cuda"))]
            DeviceKind::Cuda => panic!("{}", self.check_built().unwrap_err()),
        }
    }

    /// A training device (autodiff on).
    pub fn training(self) -> Device {
        self.inference().autodiff()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_device_parses_and_only_a_gpu_build_opens_cuda() {
        #[derive(Deserialize)]
        struct C {
            device: DeviceKind,
        }
        for (name, kind) in [("flex", DeviceKind::Flex), ("ndarray", DeviceKind::Ndarray), ("cuda", DeviceKind::Cuda)] {
            assert_eq!(toml::from_str::<C>(&format!("device = \"{name}\"")).unwrap().device, kind);
        }
        assert!(DeviceKind::Flex.check_built().is_ok() && DeviceKind::Ndarray.check_built().is_ok());
        let cuda = DeviceKind::Cuda.check_built();
        if cfg!(feature = "cuda") {
            assert!(cuda.is_ok());
        } else {
            assert!(cuda.unwrap_err().contains("--features cuda"));
        }
    }
}

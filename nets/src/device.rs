//! Which burn device the networks run on: a config value, `flex` (burn's pure-Rust CPU backend) by default, `ndarray` selectable, `wgpu` (a GPU) in builds with burn's wgpu backend.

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
    /// A GPU through burn's wgpu backend (Vulkan, Metal or DX12; the adapter wgpu prefers, a
    /// high-power one first, or `CUBECL_WGPU_DEFAULT_DEVICE`): only in builds with the `wgpu`
    /// feature (`cargo build --release --features wgpu`); elsewhere a config naming it is rejected.
    Wgpu,
}

impl DeviceKind {
    /// Whether this build can open the device; the message says how to get one that can.
    pub fn check_built(self) -> Result<(), String> {
        match self {
            DeviceKind::Wgpu if !cfg!(feature = "wgpu") => {
                Err("\"wgpu\" needs a build with burn's wgpu GPU backend: cargo build --release --features wgpu".into())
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
            #[cfg(feature = "wgpu")]
            DeviceKind::Wgpu => Device::wgpu(burn::tensor::DeviceKind::DefaultDevice),
            #[cfg(not(feature = "wgpu"))]
            DeviceKind::Wgpu => panic!("{}", self.check_built().expect_err("wgpu is not built")),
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
    fn every_device_parses_and_only_a_gpu_build_opens_wgpu() {
        #[derive(Deserialize)]
        struct C {
            device: DeviceKind,
        }
        for (name, kind) in [("flex", DeviceKind::Flex), ("ndarray", DeviceKind::Ndarray), ("wgpu", DeviceKind::Wgpu)] {
            assert_eq!(toml::from_str::<C>(&format!("device = \"{name}\"")).unwrap().device, kind);
        }
        assert!(DeviceKind::Flex.check_built().is_ok() && DeviceKind::Ndarray.check_built().is_ok());
        let gpu = DeviceKind::Wgpu.check_built();
        if cfg!(feature = "wgpu") {
            assert!(gpu.is_ok());
        } else {
            assert!(gpu.unwrap_err().contains("--features wgpu"));
        }
    }
}

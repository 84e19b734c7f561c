//! The burn modules every role shares — for now the SPiRL skill model (encoder q, decoder π_l, prior p), diagonal Gaussians and weights ↔ bytes.

pub mod device;
pub mod error;
pub mod gaussian;
pub mod lstm;
pub mod mlp;
pub mod skill;
pub mod weights;

pub use device::DeviceKind;
pub use error::NetsError;
pub use gaussian::DiagGaussian;
pub use skill::{SkillBatch, SkillLoss, SkillModel, SkillModelConfig};

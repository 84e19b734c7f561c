//! The burn modules every role shares: the SPiRL skill model, the high-level policy π_h and its twin Q, the Set Transformer task encoder, SAC pieces, Gaussians and weights ↔ bytes.

pub mod critic;
pub mod device;
pub mod error;
pub mod gaussian;
pub mod highlevel;
pub mod lstm;
pub mod mlp;
pub mod sac;
pub mod set_transformer;
pub mod skill;
pub mod weights;

pub use critic::TwinQ;
pub use device::DeviceKind;
pub use error::NetsError;
pub use gaussian::DiagGaussian;
pub use highlevel::{HighLevelNetConfig, HighPolicy};
pub use sac::{KlCoefficient, clipped_kl, polyak};
pub use set_transformer::{TaskEncoder, TaskEncoderConfig};
pub use skill::{SkillBatch, SkillLoss, SkillModel, SkillModelConfig};

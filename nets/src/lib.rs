//! The burn modules every role shares: the SPiRL skill model, the high-level policy π_h and its twin Q, the Set Transformer task encoder, SISL's π_imp, RND and reward model, SAC pieces, Gaussians and weights ↔ bytes.

pub mod allocator;
pub mod critic;
pub mod device;
pub mod error;
pub mod gaussian;
pub mod highlevel;
pub mod imp_policy;
pub mod lstm;
pub mod lstm_cell;
pub mod lstm_kernels;
pub mod mlp;
pub mod reward_model;
pub mod rnd;
pub mod running_stats;
pub mod sac;
pub mod set_transformer;
pub mod shards;
pub mod skill;
pub mod weights;

pub use critic::TwinQ;
pub use device::DeviceKind;
pub use error::NetsError;
pub use gaussian::DiagGaussian;
pub use highlevel::{HighLevelNetConfig, HighPolicy};
pub use imp_policy::{ImpNetConfig, ImpPolicy, TanhGaussian};
pub use mlp::Activation;
pub use reward_model::{RewardModel, RewardModelConfig};
pub use rnd::{Rnd, RndConfig, RndStep};
pub use running_stats::{RowGroup, row_groups};
pub use sac::{KlCoefficient, clipped_kl, polyak};
pub use set_transformer::{TaskEncoder, TaskEncoderConfig};
pub use shards::{GradShards, Shard};
pub use skill::{LossReduction, SkillBatch, SkillLoss, SkillModel, SkillModelConfig, SkillObjective};

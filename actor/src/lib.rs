//! The actor role: hosts the environments of the episodes the learner orders, acts with π_h (skills every H_s steps, decoded by π_l) and writes each episode straight into shared memory.

pub mod nets_cache;
pub mod rollout;

pub use nets_cache::NetsCache;
pub use rollout::{RolloutStats, run_order};

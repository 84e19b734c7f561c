//! The learner role: per-task high-level buffers, KL-regularised SAC with the Set Transformer task encoder (SiMPL), SISL's π_imp with RND, meta-test fine-tuning (and the flat SAC baselines), checkpoints; the clock of the run.

pub mod buffer;
pub mod checkpoint;
pub mod final_eval;
pub mod imp_sac;
pub mod improvement;
pub mod io;
pub mod iteration;
pub mod learner;
pub mod meta_test;
pub mod report;
pub mod sac;
pub mod test_agents;
pub mod transitions;
pub mod update;

pub use learner::Learner;

//! The learner role: the clock of a run (orders, collection, logs, checkpoints) and the algorithms it runs behind one trait (`algos`), with meta-test over per-task agents (`test_agents`).

pub mod algos;
pub mod buffer;
pub mod checkpoint;
pub mod checkpoint_contexts;
pub mod clock;
pub mod encoder_kl;
pub mod final_eval;
pub mod flat_sac;
pub mod her;
pub mod improvement;
pub mod io;
pub mod iteration;
pub mod learner;
pub mod meta_test;
pub mod report;
pub mod sac;
pub mod task_batch;
pub mod task_contexts;
pub mod test_agents;
pub mod transitions;
pub mod transport;
pub mod update;

pub use learner::{Learner, LearnerSetup};

//! The meta-learning algorithms behind one trait, and the one `match` that picks a run's (as `sisl_envs::world` does for worlds).
//!
//! The clock ([`crate::Learner`]) runs every iteration the same way — sample tasks → the
//! algorithm's orders → publish → collect in episode order → the algorithm observes → its updates →
//! log → its after-iteration hook → checkpoint — and meta-test as one loop over the algorithm's
//! per-task agents. Adding an algorithm is one file here and one arm below (see docs/architecture.md).

pub mod from_scratch;
pub mod pearl;
pub mod simpl;
pub mod sisl;

use std::path::Path;

use sisl_config::Algo;
use sisl_nets::KlCoefficient;
use sisl_protocol::EpisodeOrder;

use crate::checkpoint::{LearnerState, LearnerWeights};
use crate::clock::{Arrived, Clock, EpisodeResult};
use crate::report::UpdateMetrics;
use crate::test_agents::TaskAgents;

/// What differs between algorithms; the clock does the rest.
pub trait MetaTrainer {
    /// Whether there is a meta-training phase (SAC and SPiRL go straight to the test tasks).
    fn meta_trains(&self) -> bool {
        true
    }
    /// Whether collection keeps each episode's low-level rows and `B_on` trajectory.
    fn low_level(&self) -> bool;
    /// A fresh run begins (SISL: `B_on` from the offline data at `offline`).
    fn start(&mut self, _c: &mut Clock, _offline: Option<&Path>) -> anyhow::Result<()> {
        Ok(())
    }
    /// This iteration's episodes for the sampled training `tasks` (in sampled order).
    fn orders(&mut self, _c: &mut Clock, _tasks: Vec<usize>) -> Vec<EpisodeOrder> {
        Vec::new()
    }
    /// The skill-refinement steps this iteration's work order asks of the skill-trainer (SISL).
    fn refine_steps(&self) -> u32 {
        0
    }
    /// Publishes the acting policies; the π_h and flat-policy versions the work order waits for.
    fn publish(&mut self, _c: &mut Clock) -> anyhow::Result<(u64, u64)> {
        Ok((0, 0))
    }
    /// Takes the iteration's episodes (in episode-id order) into its buffers; their outcomes, in
    /// the order they are logged.
    fn observe(&mut self, _c: &mut Clock, _arrived: Vec<Arrived>) -> anyhow::Result<Vec<EpisodeResult>> {
        Ok(Vec::new())
    }
    /// The iteration's gradient updates on what it observed: their averages and how many.
    fn update(&mut self, _c: &mut Clock) -> anyhow::Result<(UpdateMetrics, usize)> {
        Ok((UpdateMetrics::default(), 0))
    }
    /// β of the task encoder's KL, for the metrics rows.
    fn beta(&self) -> f64;
    /// After an iteration is logged and before its checkpoint (SISL: the K_iter skill refresh).
    fn after_iteration(&mut self, _c: &mut Clock) -> anyhow::Result<()> {
        Ok(())
    }
    /// Work a resumed run owes first (SISL: the refresh it was waiting for); true when it did some.
    fn finish_pending(&mut self, _c: &mut Clock) -> anyhow::Result<bool> {
        Ok(false)
    }
    /// At the end of meta-training (SISL: the episode ids of its `B_on` copies).
    fn end_training(&self, _c: &Clock) -> anyhow::Result<()> {
        Ok(())
    }
    /// Writes its buffers (and SISL's networks) into the checkpoint directory `dir`; returns what
    /// the clock's checkpoint files hold of it.
    fn save(&self, c: &Clock, dir: &Path) -> anyhow::Result<Saved>;
    /// Loads a checkpoint's networks and coefficients (meta-test of a finished run).
    fn restore(&mut self, w: &LearnerWeights, state: &LearnerState, dir: &Path) -> anyhow::Result<()>;
    /// Continues meta-training from the checkpoint in `dir` after [`Self::restore`]: the buffers,
    /// SISL's parts; says what it resumed with (for the log line).
    fn resume(&mut self, c: &mut Clock, dir: &Path, state: &LearnerState) -> anyhow::Result<String>;
    /// Meta-test's per-task agents.
    fn test_agents(&mut self, c: &mut Clock, n_tasks: usize) -> anyhow::Result<Box<dyn TaskAgents>>;
}

/// An algorithm's part of a checkpoint's `state.json` and weight files.
pub struct Saved {
    pub weights: LearnerWeights,
    pub alpha: KlCoefficient,
    pub beta: crate::encoder_kl::EncoderKl,
    pub imp_alpha: Option<KlCoefficient>,
    pub refresh_due: bool,
    pub reward_steps: Option<u64>,
    pub refine_steps: Option<u32>,
}

/// The run's algorithm over `train_tasks` training tasks: the one place that names each type.
pub fn for_run(c: &Clock, train_tasks: usize) -> Box<dyn MetaTrainer> {
    match c.config.run.algo {
        Algo::Simpl => Box::new(simpl::Simpl::new(c, train_tasks)),
        Algo::Sisl => Box::new(sisl::Sisl::new(c, train_tasks)),
        Algo::Pearl | Algo::PearlRnd => Box::new(pearl::Pearl::new(c, train_tasks)),
        Algo::Sac | Algo::SacRnd | Algo::SacHer | Algo::Spirl => Box::new(from_scratch::FromScratch::new(c)),
    }
}

//! Meta-test's per-task agents: one policy, buffer and fine-tuning rule per test task, behind one trait.
//!
//! π_h copies over skills ([`high::HighAgents`]: SPiRL from scratch, SiMPL and SISL from the
//! meta-trained π_h) or flat SACs ([`flat::FlatAgents`]: SAC from scratch, PEARL from its
//! meta-trained π(a | s, e)), and how their policies reach the actors: slot `1 + task` of one policy
//! service. The meta-test loop is [`crate::meta_test`].

mod context;
pub mod flat;
pub mod high;

pub use context::posterior_means;

use sisl_protocol::{EpisodeOrder, EpisodeSet, PolicyKind, WorkOrder};

use crate::clock::{Arrived, Clock};
use crate::report::UpdateMetrics;

/// The test tasks' agents, task `i` on policy slot `1 + i` of [`TaskAgents::service`].
pub trait TaskAgents {
    /// Which policy service their policies go out on (and so which policy the actors run).
    fn service(&self) -> PolicyService;
    /// Each task's latent e (empty where the policy takes none).
    fn latents(&self) -> &[Vec<f32>];
    /// Each task's current policy weights.
    fn weights(&self) -> Vec<Vec<u8>>;
    /// Takes an episode of `task` into its buffer; returns the transitions it added.
    fn observe(&mut self, task: usize, episode: &Arrived) -> usize;
    /// Fine-tunes every task's agent on its buffer after `new_rows[task]` new transitions, task by
    /// task; returns the iteration's averaged metrics and the number of updates.
    fn fine_tune(&mut self, c: &mut Clock, new_rows: &[usize]) -> anyhow::Result<(UpdateMetrics, usize)>;
}

/// Which policy service per-task policies go out on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PolicyService {
    /// π_h over skills (SPiRL, SiMPL, SISL).
    High,
    /// Flat π(a | s[, e]) on the flat-policy service (SAC, PEARL).
    Flat,
}

impl PolicyService {
    /// The policy kind the actors run for an episode on this service.
    pub fn kind(self) -> PolicyKind {
        match self {
            PolicyService::High => PolicyKind::High,
            PolicyService::Flat => PolicyKind::Flat,
        }
    }
}

/// Publishes each test task's policy `weights[task]` on slot `1 + task` of `service`; returns the
/// version of the last one (what a work order waits for).
pub fn publish_task_policies(l: &mut Clock, service: PolicyService, weights: &[Vec<u8>]) -> anyhow::Result<u64> {
    let mut version = 0;
    for (task, bytes) in weights.iter().enumerate() {
        version = publish_on(l, service, 1 + task as u32, bytes)?;
    }
    Ok(version)
}

/// Publishes `bytes` on `slot` of `service`; the new version.
pub fn publish_on(l: &mut Clock, service: PolicyService, slot: u32, bytes: &[u8]) -> anyhow::Result<u64> {
    match service {
        PolicyService::High => l.io.publish_policy(l.updates, slot, bytes),
        PolicyService::Flat => l.io.publish_flat(l.updates, slot, bytes),
    }
}

/// Test task `task`'s episode under its own policy (slot `1 + task` of `service`), sampled or
/// at the policy's mean.
pub(crate) fn test_order(l: &mut Clock, service: PolicyService, task: usize, latent: Vec<f32>, stochastic: bool) -> EpisodeOrder {
    l.order(service.kind(), EpisodeSet::Test, task, latent, stochastic, 1 + task as u32)
}

/// A work order whose episodes run on `service` at weight version `version` (the other
/// service's version is the one the actors already hold).
pub(crate) fn work_order(l: &Clock, service: PolicyService, iteration: u32, version: u64, episodes: Vec<EpisodeOrder>) -> WorkOrder {
    let (policy_version, flat_version) = match service {
        PolicyService::High => (version, 0),
        PolicyService::Flat => (l.io.policy_version(), version),
    };
    WorkOrder { iteration, policy_version, skill_version: l.skill_version, flat_version, refine_steps: 0, episodes }
}

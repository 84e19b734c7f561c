//! What the learner needs of the wire, as a trait: the iceoryx2 ports of [`crate::io::LearnerIo`] in a run, an in-process fake in the clock's unit tests.

use std::collections::BTreeSet;
use std::time::Duration;

use sisl_nets::SkillModel;
use sisl_protocol::{TrajectoryView, WorkOrder};

use crate::io::Collected;

/// What the wire dropped or re-routed, for `summary.json`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WireCounts {
    /// Trajectories that failed validation or were not the episode ordered under their id.
    pub rejected: u64,
    /// Episodes that arrived twice or unasked.
    pub duplicates: u64,
    /// Episodes re-addressed because their actor's process died.
    pub reassigned: u64,
}

/// The learner's side of the wire.
pub trait Transport {
    /// Waits for the skill weights and loads them into `template`; their version.
    fn wait_for_skills(&mut self, template: SkillModel, timeout: Duration) -> anyhow::Result<(SkillModel, u64)>;
    /// Waits until `actors` actors have connected.
    fn wait_for_actors(&mut self, actors: usize, timeout: Duration) -> anyhow::Result<()>;
    /// Counts the actors that connect before none has joined for `settle`.
    fn discover_actors(&mut self, timeout: Duration, settle: Duration) -> anyhow::Result<usize>;
    /// Publishes π_h weights in `slot`; the new version.
    fn publish_policy(&mut self, step: u64, slot: u32, bytes: &[u8]) -> anyhow::Result<u64>;
    /// Publishes flat-policy weights in `slot`; the new version.
    fn publish_flat(&mut self, step: u64, slot: u32, bytes: &[u8]) -> anyhow::Result<u64>;
    /// Publishes R̂'s weights for the skill-trainer.
    fn publish_reward_model(&mut self, step: u64, bytes: &[u8]) -> anyhow::Result<u64>;
    /// Asks the skill-trainer for its refined skills.
    fn request_refresh(&mut self, iteration: u32) -> anyhow::Result<()>;
    /// Ids of the actors alive now.
    fn live_actors(&self) -> BTreeSet<u32>;
    /// Sends `order` and calls `on_episode` once for each of its episodes as they arrive.
    fn run_order(&mut self, order: WorkOrder, timeout: Duration, on_episode: &mut dyn FnMut(&TrajectoryView)) -> anyhow::Result<Collected>;
    /// The newest published π_h version.
    fn policy_version(&self) -> u64;
    fn counts(&self) -> WireCounts;
    /// Tells every actor (and the skill-trainer) to exit.
    fn stop(&mut self) -> anyhow::Result<()>;
}

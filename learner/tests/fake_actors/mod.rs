//! Actors in the same process for the clock's tests: every ordered episode arrives at once, a deterministic synthetic trajectory made from its seed (tasks of even index succeed at the last step).

use std::collections::BTreeSet;
use std::time::Duration;

use rand::RngExt;
use sisl_core::rng::seeded;
use sisl_nets::SkillModel;
use sisl_protocol::{PROTOCOL_VERSION, PolicyKind, TrajectoryDims, TrajectoryHeader, TrajectoryView, WorkOrder};

use sisl_learner::io::Collected;
use sisl_learner::transport::{Transport, WireCounts};

/// Actors in the same process: every ordered episode arrives at once, made from its seed.
pub struct FakeActors {
    pub dims: TrajectoryDims,
    pub policy_version: u64,
    pub flat_version: u64,
    pub skill_version: u64,
    /// Every work order, as sent.
    pub orders: Orders,
}

impl FakeActors {
    /// A `2 · H_s`-step episode of `o` drawn from its seed; tasks of even index reach their goal
    /// at the last step (reward 1, a true terminal).
    fn episode(&self, o: &sisl_protocol::EpisodeOrder, order: &WorkOrder) -> (TrajectoryHeader, Vec<f32>) {
        let d = self.dims;
        let len = (2 * d.horizon).min(d.max_steps);
        let mut rng = seeded(o.seed, 7);
        let mut payload = vec![0.0f32; d.capacity()];
        let success = o.task.is_multiple_of(2);
        for t in 0..len {
            let row = &mut payload[t * d.row()..(t + 1) * d.row()];
            for x in &mut row[..d.state + d.action] {
                *x = rng.random_range(-1.0..1.0);
            }
            let last = success && t == len - 1;
            row[d.state + d.action] = if last { 1.0 } else { 0.0 };
            row[d.state + d.action + 1] = if last { 1.0 } else { 0.0 };
        }
        for x in &mut payload[len * d.row()..len * d.row() + d.state] {
            *x = rng.random_range(-1.0..1.0);
        }
        for x in &mut payload[d.skill_offset()..d.skill_offset() + d.skills(len) * d.z] {
            *x = rng.random_range(-1.0..1.0);
        }
        let flat = o.policy == PolicyKind::Flat;
        let header = TrajectoryHeader {
            protocol: PROTOCOL_VERSION,
            actor: o.actor,
            seq: o.episode,
            run: 0,
            episode: o.episode,
            iteration: order.iteration,
            task: o.task,
            task_set: o.task_set as u32,
            policy: o.policy as u32,
            policy_version: if flat { order.flat_version } else { order.policy_version },
            skill_version: order.skill_version,
            len: len as u32,
            terminated: success as u32,
            ret: if success { 1.0 } else { 0.0 },
            state_dim: d.state as u16,
            action_dim: d.action as u16,
            z_dim: d.z as u16,
            horizon: d.horizon as u16,
        };
        (header, payload)
    }
}

impl Transport for FakeActors {
    /// The same weights under the next version (a refresh's "refined" skills).
    fn wait_for_skills(&mut self, template: SkillModel, _timeout: Duration) -> anyhow::Result<(SkillModel, u64)> {
        self.skill_version += 1;
        Ok((template, self.skill_version))
    }

    fn wait_for_actors(&mut self, _actors: usize, _timeout: Duration) -> anyhow::Result<()> {
        Ok(())
    }

    fn discover_actors(&mut self, _timeout: Duration, _settle: Duration) -> anyhow::Result<usize> {
        Ok(1)
    }

    fn publish_policy(&mut self, _step: u64, _slot: u32, _bytes: &[u8]) -> anyhow::Result<u64> {
        self.policy_version += 1;
        Ok(self.policy_version)
    }

    fn publish_flat(&mut self, _step: u64, _slot: u32, _bytes: &[u8]) -> anyhow::Result<u64> {
        self.flat_version += 1;
        Ok(self.flat_version)
    }

    fn publish_reward_model(&mut self, step: u64, _bytes: &[u8]) -> anyhow::Result<u64> {
        Ok(step)
    }

    fn request_refresh(&mut self, _iteration: u32) -> anyhow::Result<()> {
        Ok(())
    }

    fn live_actors(&self) -> BTreeSet<u32> {
        BTreeSet::from([0])
    }

    fn run_order(
        &mut self,
        order: WorkOrder,
        _timeout: Duration,
        on_episode: &mut dyn FnMut(&TrajectoryView),
    ) -> anyhow::Result<Collected> {
        let mut env_steps = 0;
        // Backwards: the clock must put them in episode-id order itself.
        for o in order.episodes.iter().rev() {
            let (header, payload) = self.episode(o, &order);
            env_steps += header.len as usize;
            on_episode(&TrajectoryView { header: &header, payload: &payload, dims: self.dims });
        }
        self.orders.borrow_mut().push(order);
        Ok(Collected { env_steps, seconds: 1e-3, policy_lag: 0.0 })
    }

    fn policy_version(&self) -> u64 {
        self.policy_version
    }

    fn counts(&self) -> WireCounts {
        WireCounts::default()
    }

    fn stop(&mut self) -> anyhow::Result<()> {
        Ok(())
    }
}

/// The work orders a fake transport received, shared with the test.
pub type Orders = std::rc::Rc<std::cell::RefCell<Vec<WorkOrder>>>;

//! The learner's side of the wire: publishes policies and work orders, waits for the actors, collects each ordered episode exactly once within a deadline.

use std::collections::BTreeSet;
use std::time::{Duration, Instant};

use anyhow::bail;
use sisl_config::Config;
use sisl_config::role::Layouts;
use sisl_nets::SkillModel;
use sisl_nets::weights::load_bytes;
use sisl_protocol::{
    BlobKind, BlobPublisher, BlobSubscriber, Control, MAX_ACTORS, PolicyKind, ServiceNames, TrajectoryDims, TrajectorySubscriber,
    TrajectoryView, WorkOrder, live_node_names, shutdown,
};

use crate::transport::{Transport, WireCounts};

pub use sisl_config::cli::Interrupted;

/// How often a collection looks for actors whose processes died.
const LIVENESS_CHECK: Duration = Duration::from_millis(250);

/// The actor an episode of `order` is addressed to.
fn actor_of(order: &WorkOrder, episode: u64) -> Option<u32> {
    order.episodes.iter().find(|e| e.episode == episode).map(|e| e.actor)
}

/// Ports of the learner.
pub struct LearnerIo {
    pub policy: BlobPublisher,
    /// Flat policies' weights (SISL's π_imp, SAC's per test task, PEARL's) and R̂'s (SISL).
    flat_policy: Option<BlobPublisher>,
    reward_model: Option<BlobPublisher>,
    control: BlobPublisher,
    trajectories: TrajectorySubscriber,
    skills: BlobSubscriber,
    pub policy_version: u64,
    /// Episodes that arrived twice or unasked, dropped.
    pub duplicates: u64,
    /// Episodes re-addressed because their actor's process died.
    pub reassigned: u64,
    /// Trajectories under an awaited episode id whose task, task set or policy differ from the order's, dropped.
    pub mismatched: u64,
    names: ServiceNames,
}

/// What one collection saw besides the episodes.
#[derive(Debug, Clone, Copy, Default)]
pub struct Collected {
    pub env_steps: usize,
    pub seconds: f64,
    /// Mean of (current policy version − the version that acted).
    pub policy_lag: f64,
}

impl LearnerIo {
    /// `train_tasks` sizes π_imp's task one-hot (SISL runs).
    pub fn open(config: &Config, names: &ServiceNames, dims: TrajectoryDims, train_tasks: usize) -> anyhow::Result<Self> {
        let layouts = Layouts::new(config, &dims, train_tasks);
        let flat_policy = match &layouts.flat_policy {
            Some(layout) => Some(BlobPublisher::new(&names.flat_policy(), BlobKind::FlatPolicy, layout)?),
            None => None,
        };
        let reward_model = match &layouts.reward_model {
            Some(layout) => Some(BlobPublisher::new(&names.reward_model(), BlobKind::RewardModel, layout)?),
            None => None,
        };
        Ok(LearnerIo {
            flat_policy,
            reward_model,
            policy: BlobPublisher::new(&names.policy(), BlobKind::Policy, &layouts.policy)?,
            control: BlobPublisher::new(&names.control(), BlobKind::Control, sisl_protocol::CONTROL_LAYOUT)?,
            trajectories: TrajectorySubscriber::new(&names.trajectories(), dims, MAX_ACTORS, names.run().hash())?,
            skills: BlobSubscriber::new(&names.skills(), BlobKind::Skills, &layouts.skills)?,
            policy_version: 0,
            duplicates: 0,
            reassigned: 0,
            mismatched: 0,
            names: names.clone(),
        })
    }

    /// Re-addresses the waiting episodes of actors whose processes are gone to the living ones
    /// (round robin in episode order) and re-sends the order; true when it did.
    fn reassign_lost(&mut self, order: &mut WorkOrder, waiting: &BTreeSet<u64>) -> anyhow::Result<bool> {
        let live: Vec<u32> = self.live_actors().into_iter().collect();
        let lost: BTreeSet<u32> = waiting.iter().filter_map(|&id| actor_of(order, id)).filter(|a| !live.contains(a)).collect();
        if lost.is_empty() || live.is_empty() {
            return Ok(false);
        }
        let mut moved = 0;
        for e in order.episodes.iter_mut().filter(|e| waiting.contains(&e.episode) && lost.contains(&e.actor)) {
            e.actor = live[moved % live.len()];
            moved += 1;
        }
        self.reassigned += moved as u64;
        eprintln!("warning: learner: actor {lost:?} is gone; {moved} episodes of iteration {} go to actors {live:?}", order.iteration);
        self.control.publish(order.iteration as u64, &Control::Work(order.clone()).to_bytes())?;
        Ok(true)
    }

    /// Hands the newest policy and control message to ports that joined late.
    fn refresh(&self) -> anyhow::Result<()> {
        self.policy.refresh()?;
        self.control.refresh()?;
        for p in [&self.flat_policy, &self.reward_model].into_iter().flatten() {
            p.refresh()?;
        }
        Ok(())
    }

    /// Trajectories dropped so far: failed validation (protocol, run, dimensions, numbers), or not
    /// the episode ordered under their id.
    pub fn rejected(&self) -> u64 {
        self.trajectories.rejected + self.mismatched
    }
}

impl Transport for LearnerIo {
    /// Waits for the skill weights (from the skill-trainer) and loads them into `template`.
    fn wait_for_skills(&mut self, template: SkillModel, timeout: Duration) -> anyhow::Result<(SkillModel, u64)> {
        let started = Instant::now();
        loop {
            if let Some(b) = self.skills.try_receive()? {
                let model = load_bytes(template, &b.bytes).map_err(|e| anyhow::anyhow!("skill weights v{}: {e}", b.header.version))?;
                return Ok((model, b.header.version));
            }
            if shutdown::requested() {
                return Err(Interrupted.into());
            }
            if started.elapsed() > timeout {
                bail!("no skill weights arrived within {timeout:?} (is the skill-trainer running?)");
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// Waits until `actors` actors have connected.
    fn wait_for_actors(&mut self, actors: usize, timeout: Duration) -> anyhow::Result<()> {
        let started = Instant::now();
        while self.trajectories.publishers() < actors {
            if shutdown::requested() {
                return Err(Interrupted.into());
            }
            if started.elapsed() > timeout {
                bail!("only {} of {actors} actors connected within {timeout:?}", self.trajectories.publishers());
            }
            let _ = self.trajectories.try_receive()?;
            self.refresh()?;
            std::thread::sleep(Duration::from_millis(5));
        }
        Ok(())
    }

    /// Waits for at least one actor, then until no other has connected for `settle`: the actor count
    /// of a run whose actors are started elsewhere (containers, `--scale actor=N`).
    fn discover_actors(&mut self, timeout: Duration, settle: Duration) -> anyhow::Result<usize> {
        self.wait_for_actors(1, timeout)?;
        let (mut count, mut since) = (self.trajectories.publishers(), Instant::now());
        while since.elapsed() < settle {
            if shutdown::requested() {
                return Err(Interrupted.into());
            }
            let now = self.trajectories.publishers();
            if now != count {
                (count, since) = (now, Instant::now());
            }
            let _ = self.trajectories.try_receive()?;
            self.refresh()?;
            std::thread::sleep(Duration::from_millis(5));
        }
        Ok(count)
    }

    /// Publishes π_h weights in `slot`; returns the new version.
    fn publish_policy(&mut self, step: u64, slot: u32, bytes: &[u8]) -> anyhow::Result<u64> {
        self.policy_version = self.policy.publish_slot(step, slot, bytes)?;
        Ok(self.policy_version)
    }

    /// Publishes flat-policy weights in `slot` (π_imp: 0); returns the new version.
    fn publish_flat(&mut self, step: u64, slot: u32, bytes: &[u8]) -> anyhow::Result<u64> {
        let p = self.flat_policy.as_mut().ok_or_else(|| anyhow::anyhow!("this run has no flat-policy service"))?;
        Ok(p.publish_slot(step, slot, bytes)?)
    }

    /// Publishes R̂'s weights for the skill-trainer.
    fn publish_reward_model(&mut self, step: u64, bytes: &[u8]) -> anyhow::Result<u64> {
        let p = self.reward_model.as_mut().ok_or_else(|| anyhow::anyhow!("this run has no reward-model service"))?;
        Ok(p.publish(step, bytes)?)
    }

    /// Asks the skill-trainer to publish its refined skills (SISL, every K_iter iterations).
    fn request_refresh(&mut self, iteration: u32) -> anyhow::Result<()> {
        self.control.publish(iteration as u64, &Control::Refresh { iteration }.to_bytes())?;
        Ok(())
    }

    /// Ids of this run's actors whose processes are alive (their iceoryx2 nodes are named by id).
    fn live_actors(&self) -> BTreeSet<u32> {
        live_node_names().iter().filter_map(|n| self.names.actor_of_node(n)).collect()
    }

    /// Sends `order` and calls `on_episode` once for each of its episodes as they arrive. When an
    /// actor's process dies, the episodes still owed by it go to the living actors (the order is
    /// re-sent; actors skip what they already ran, and an episode that arrives twice counts once).
    fn run_order(&mut self, order: WorkOrder, timeout: Duration, on_episode: &mut dyn FnMut(&TrajectoryView)) -> anyhow::Result<Collected> {
        let _span = tracing::info_span!("collect", episodes = order.episodes.len()).entered();
        let (begun, mut started, mut checked) = (Instant::now(), Instant::now(), Instant::now());
        let mut order = order;
        let mut waiting: BTreeSet<u64> = order.episodes.iter().map(|e| e.episode).collect();
        self.control.publish(order.iteration as u64, &Control::Work(order.clone()).to_bytes())?;
        let mut got = Collected::default();
        let mut lag_sum = 0.0;
        let total = waiting.len();
        while !waiting.is_empty() {
            match self.trajectories.try_receive()? {
                Some(t) => {
                    let h = t.header();
                    if !waiting.contains(&h.episode) {
                        self.duplicates += 1;
                        continue;
                    }
                    // A well-formed trajectory that is not the episode ordered under that id (a rogue
                    // or confused publisher) is dropped; the real one is still awaited.
                    let ordered = order.episodes.iter().find(|e| e.episode == h.episode);
                    if ordered.is_none_or(|e| (e.task, e.task_set as u32, e.policy as u32) != (h.task, h.task_set, h.policy)) {
                        self.mismatched += 1;
                        continue;
                    }
                    waiting.remove(&h.episode);
                    let _span = tracing::info_span!("receive", steps = t.len()).entered();
                    got.env_steps += t.len();
                    if t.header().policy == PolicyKind::High as u32 {
                        lag_sum += self.policy_version.saturating_sub(t.header().policy_version) as f64;
                    }
                    on_episode(&t.view());
                }
                None => {
                    if shutdown::requested() {
                        return Err(Interrupted.into());
                    }
                    if checked.elapsed() > LIVENESS_CHECK {
                        checked = Instant::now();
                        if self.reassign_lost(&mut order, &waiting)? {
                            started = Instant::now();
                        }
                    }
                    if started.elapsed() > timeout {
                        let actors: BTreeSet<u32> = waiting.iter().filter_map(|&id| actor_of(&order, id)).collect();
                        bail!(
                            "{} of {total} episodes of iteration {} did not arrive within {timeout:?} (actors {actors:?})",
                            waiting.len(),
                            order.iteration
                        );
                    }
                    self.refresh()?;
                    std::thread::sleep(Duration::from_micros(200));
                }
            }
        }
        got.seconds = begun.elapsed().as_secs_f64();
        got.policy_lag = lag_sum / total.max(1) as f64;
        Ok(got)
    }

    /// Tells every actor (and the skill-trainer) to exit.
    fn stop(&mut self) -> anyhow::Result<()> {
        self.control.publish(u64::MAX, &Control::Stop.to_bytes())?;
        Ok(())
    }

    fn policy_version(&self) -> u64 {
        self.policy_version
    }

    fn counts(&self) -> WireCounts {
        WireCounts { rejected: self.rejected(), duplicates: self.duplicates, reassigned: self.reassigned }
    }
}

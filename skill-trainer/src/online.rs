//! The skill-trainer's copies of `B_on^i`, fed from the same trajectory stream the learner reads (each training episode its order marks for `B_on` offered once, anything else dropped), and H_s-step windows drawn from them.

use std::collections::{BTreeSet, HashMap, VecDeque};
use std::path::Path;

use rand::RngExt;
use sisl_core::replay::{OnlineBuffer, OnlineTrajectory};
use sisl_protocol::{EpisodeSet, TrajectoryDims, TrajectorySubscriber, WorkOrder};

/// Trajectories kept while their work order has not been read yet (the two services race); the
/// oldest go first beyond this.
const MAX_PARKED: usize = 4096;

/// An arrived trajectory: episode id, (task, policy) it claims, and its rows.
type Parked = (u64, (u32, u32), OnlineTrajectory);

/// `B_on^i` for every training task, and the trajectory subscription that fills them.
pub struct OnlineCopies {
    pub buffers: Vec<OnlineBuffer>,
    seen: BTreeSet<u64>,
    /// Training episodes of the work orders read so far and not yet arrived: id → ((task,
    /// policy), whether the order offers it to `B_on`).
    ordered: HashMap<u64, ((u32, u32), bool)>,
    /// Arrived before their order was read.
    parked: VecDeque<Parked>,
    /// Ordered episodes that arrived, waiting for [`OnlineCopies::commit`]: (task, trajectory).
    staged: Vec<(usize, OnlineTrajectory)>,
    /// Trajectories dropped: not what was ordered under their id, or never ordered.
    pub dropped: u64,
    subscriber: TrajectorySubscriber,
    dims: TrajectoryDims,
    /// γ of each trajectory's discounted return (`sisl.online_gamma`, as the learner's).
    gamma: f64,
}

impl OnlineCopies {
    pub fn new(subscriber: TrajectorySubscriber, dims: TrajectoryDims, tasks: usize, capacity: usize, gamma: f64) -> Self {
        OnlineCopies {
            buffers: (0..tasks).map(|_| OnlineBuffer::new(capacity, dims.state, dims.action)).collect(),
            seen: BTreeSet::new(),
            ordered: HashMap::new(),
            parked: VecDeque::new(),
            staged: Vec::new(),
            dropped: 0,
            subscriber,
            dims,
            gamma,
        }
    }

    /// Notes the training episodes of a work order (only episodes their order marks `online`
    /// enter `B_on`, as in the learner) and stages those that arrived before it was read.
    pub fn note_order(&mut self, order: &WorkOrder) -> anyhow::Result<()> {
        for e in order.episodes.iter().filter(|e| e.task_set == EpisodeSet::Train && !self.seen.contains(&e.episode)) {
            self.ordered.insert(e.episode, ((e.task, e.policy as u32), e.online));
        }
        for (id, claim, traj) in std::mem::take(&mut self.parked) {
            self.accept(id, claim, traj)?;
        }
        Ok(())
    }

    /// Stages every waiting training-set episode not seen before; returns how many arrived.
    /// Test-set episodes (meta-test) and repeats are skipped; one that claims another task or
    /// policy than its order is dropped and counted.
    pub fn drain(&mut self) -> anyhow::Result<usize> {
        let mut n = 0;
        while let Some(t) = self.subscriber.try_receive()? {
            let h = *t.header();
            if h.task_set != EpisodeSet::Train as u32 || self.seen.contains(&h.episode) {
                continue;
            }
            let view = t.view();
            let rows = (0..t.len()).map(|k| view.row(k));
            let dims = (self.dims.state, self.dims.action);
            let traj = OnlineTrajectory::from_rows(h.episode, h.ret as f64, self.gamma, dims, rows, view.final_state());
            n += self.accept(h.episode, (h.task, h.policy), traj)? as usize;
        }
        Ok(n)
    }

    /// Offers `traj` if it is the episode ordered under `id`, parks it if its order is unknown yet.
    fn accept(&mut self, id: u64, claim: (u32, u32), traj: OnlineTrajectory) -> anyhow::Result<bool> {
        match self.ordered.get(&id) {
            None => {
                if self.parked.len() == MAX_PARKED {
                    self.parked.pop_front();
                    self.dropped += 1;
                }
                self.parked.push_back((id, claim, traj));
                Ok(false)
            }
            Some(&(expected, _)) if expected != claim || claim.0 as usize >= self.buffers.len() => {
                self.dropped += 1;
                Ok(false)
            }
            Some(&(_, online)) => {
                self.ordered.remove(&id);
                self.seen.insert(id);
                if online && !traj.is_empty() {
                    self.staged.push((claim.0 as usize, traj));
                }
                Ok(true)
            }
        }
    }

    /// Offers every staged episode to its `B_on^i`. Called at iteration boundaries only, so the
    /// refinement steps of an iteration see the same buffers however fast episodes arrive.
    pub fn commit(&mut self) -> anyhow::Result<()> {
        for (task, traj) in std::mem::take(&mut self.staged) {
            self.buffers[task].offer(traj)?;
        }
        Ok(())
    }

    /// Ḡ_on: the mean over tasks with data of each buffer's mean return (None when all are empty).
    pub fn mean_return(&self) -> Option<f64> {
        let per_task: Vec<f64> = self.buffers.iter().filter_map(OnlineBuffer::mean_return).collect();
        (!per_task.is_empty()).then(|| per_task.iter().sum::<f64>() / per_task.len() as f64)
    }

    /// `n` windows of `horizon` steps: a task drawn uniformly among those holding a trajectory at
    /// least `horizon` long (the 1/N Σ_i of Eq. 6), a window uniformly among its windows.
    /// States `[n, horizon, state]`, actions `[n, horizon, action]`; empty when no window fits.
    pub fn sample_windows(&self, n: usize, horizon: usize, rng: &mut impl rand::Rng) -> (Vec<f32>, Vec<f32>) {
        self.sample_windows_of(|_| true, n, horizon, rng)
    }

    /// Like [`Self::sample_windows`] over the online trajectories only (not the offline ones
    /// `B_on` started from): what the online policies found.
    pub fn sample_online_windows(&self, n: usize, horizon: usize, rng: &mut impl rand::Rng) -> (Vec<f32>, Vec<f32>) {
        self.sample_windows_of(|t| !t.is_offline(), n, horizon, rng)
    }

    fn sample_windows_of(
        &self,
        keep: impl Fn(&OnlineTrajectory) -> bool,
        n: usize,
        horizon: usize,
        rng: &mut impl rand::Rng,
    ) -> (Vec<f32>, Vec<f32>) {
        let (sd, ad) = (self.dims.state, self.dims.action);
        let windows =
            |b: &OnlineBuffer| b.trajectories().iter().filter(|t| keep(t)).map(|t| (t.len() + 1).saturating_sub(horizon)).sum::<usize>();
        let ready: Vec<usize> = (0..self.buffers.len()).filter(|&i| windows(&self.buffers[i]) > 0).collect();
        let (mut s, mut a) = (Vec::new(), Vec::new());
        if ready.is_empty() {
            return (s, a);
        }
        for _ in 0..n {
            let b = &self.buffers[ready[rng.random_range(0..ready.len())]];
            let mut k = rng.random_range(0..windows(b));
            for t in b.trajectories().iter().filter(|t| keep(t)) {
                let w = (t.len() + 1).saturating_sub(horizon);
                if k < w {
                    s.extend_from_slice(&t.states[k * sd..(k + horizon) * sd]);
                    a.extend_from_slice(&t.actions[k * ad..(k + horizon) * ad]);
                    break;
                }
                k -= w;
            }
        }
        (s, a)
    }

    /// Writes the episode ids each buffer holds (best first) as JSON, so a run can check that
    /// the learner's and the skill-trainer's copies agree.
    pub fn write_digest(&self, path: &Path) -> anyhow::Result<()> {
        let ids: Vec<Vec<u64>> = self.buffers.iter().map(OnlineBuffer::episode_ids).collect();
        std::fs::write(path, serde_json::to_vec(&ids)?)?;
        Ok(())
    }
}

//! The skill-trainer's copies of `B_on^i`, fed from the same trajectory stream the learner reads (each training episode of the run offered once), and H_s-step windows drawn from them.

use std::collections::BTreeSet;
use std::path::Path;

use rand::RngExt;
use sisl_envs::dataset::{OnlineBuffer, OnlineTrajectory};
use sisl_protocol::{TrajectoryDims, TrajectorySubscriber};

/// `B_on^i` for every training task, and the trajectory subscription that fills them.
pub struct OnlineCopies {
    pub buffers: Vec<OnlineBuffer>,
    seen: BTreeSet<u64>,
    subscriber: TrajectorySubscriber,
    dims: TrajectoryDims,
}

impl OnlineCopies {
    pub fn new(subscriber: TrajectorySubscriber, dims: TrajectoryDims, tasks: usize, capacity: usize) -> Self {
        OnlineCopies {
            buffers: (0..tasks).map(|_| OnlineBuffer::new(capacity, dims.state, dims.action)).collect(),
            seen: BTreeSet::new(),
            subscriber,
            dims,
        }
    }

    /// Offers every waiting training-set episode not seen before; returns how many arrived.
    /// Test-set episodes (meta-test) and repeats are skipped; a task index out of range is an
    /// error of the sender, counted and skipped.
    pub fn drain(&mut self) -> anyhow::Result<usize> {
        let mut n = 0;
        while let Some(t) = self.subscriber.try_receive()? {
            let h = *t.header();
            if h.task_set != 0 || !self.seen.insert(h.episode) {
                continue;
            }
            let Some(buffer) = self.buffers.get_mut(h.task as usize) else {
                eprintln!("warning: skill-trainer: dropped episode {} of unknown task {}", h.episode, h.task);
                continue;
            };
            let traj =
                OnlineTrajectory::from_rows(h.episode, h.ret as f64, self.dims.state, self.dims.action, (0..t.len()).map(|k| t.row(k)));
            if !traj.is_empty() {
                buffer.offer(traj)?;
            }
            n += 1;
        }
        Ok(n)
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
        let (sd, ad) = (self.dims.state, self.dims.action);
        let windows = |b: &OnlineBuffer| b.trajectories().iter().map(|t| (t.len() + 1).saturating_sub(horizon)).sum::<usize>();
        let ready: Vec<usize> = (0..self.buffers.len()).filter(|&i| windows(&self.buffers[i]) > 0).collect();
        let (mut s, mut a) = (Vec::new(), Vec::new());
        if ready.is_empty() {
            return (s, a);
        }
        for _ in 0..n {
            let b = &self.buffers[ready[rng.random_range(0..ready.len())]];
            let mut k = rng.random_range(0..windows(b));
            for t in b.trajectories() {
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

//! A meta-trained SiMPL or SISL learner read back from its checkpoint for the analyses (`sisl tsne`): the task encoder q_e, and each training task's RL buffer (z ~ π_h as acted) and encoder buffer (its contexts).

use std::path::Path;

use burn::tensor::{Device, Tensor, TensorData};
use rand::RngExt;
use sisl_config::Config;
use sisl_config::run_dir::learner_checkpoint;
use sisl_nets::TaskEncoder;
use sisl_nets::weights::load_bytes;

use crate::buffer::{RowLayout, TransitionRing};
use crate::checkpoint;

pub struct CheckpointContexts {
    encoder: TaskEncoder,
    /// Per training task: high-level transitions `[s, z, Σr, done, s']` since the last refresh.
    pub rl: Vec<TransitionRing>,
    /// Per training task: the prior-e episodes' transitions contexts are drawn from.
    pub enc: Vec<TransitionRing>,
    pub layout: RowLayout,
    context_size: usize,
    device: Device,
}

impl CheckpointContexts {
    /// Reads the learner checkpoint of `run_dir` (a run of `config`, skills as actions) with
    /// `tasks` training tasks of `state`-wide states.
    pub fn read(config: &Config, run_dir: &Path, state: usize, tasks: usize) -> anyhow::Result<Self> {
        let dir = learner_checkpoint(run_dir);
        let (weights, _) = checkpoint::load(&dir)?;
        let hl = &config.high_level;
        let layout = RowLayout { state, z: config.skills.model.z_dim };
        let device = config.run.device.inference();
        let template = hl.encoder.init(layout.width(), hl.net.e_dim, &device);
        let encoder = load_bytes(template, &weights.encoder).map_err(|e| anyhow::anyhow!("{}: {e}", dir.join("encoder.bpk").display()))?;
        let mut rl = checkpoint::load_buffers(&dir, layout, hl.buffer_size, 2 * tasks)?;
        let enc = rl.split_off(tasks);
        Ok(CheckpointContexts { encoder, rl, enc, layout, context_size: hl.context_size, device })
    }

    /// The share of all training tasks' encoder-buffer rows that carry a reward (Σr > 0): what a
    /// context can tell tasks apart by in a sparse-reward world.
    pub fn rewarded_share(&self) -> f64 {
        let r = self.layout.state + self.layout.z;
        let (mut rewarded, mut rows) = (0usize, 0usize);
        for buffer in &self.enc {
            rows += buffer.len();
            rewarded += (0..buffer.len()).filter(|&i| buffer.row(i)[r] > 0.0).count();
        }
        rewarded as f64 / rows.max(1) as f64
    }

    /// q_e's mean for each of `count` contexts of `context_size` rows drawn (with replacement) from
    /// `task`'s encoder buffer as the learner draws them, or from only its newest `newest` rows (to
    /// compare runs whose buffers hold different amounts); none when the buffer is empty.
    pub fn task_latents(&self, task: usize, count: usize, newest: Option<usize>, rng: &mut impl rand::Rng) -> Vec<Vec<f32>> {
        let buffer = &self.enc[task];
        if buffer.is_empty() {
            return Vec::new();
        }
        let w = self.layout.width();
        let pool = buffer.newest(newest.unwrap_or(buffer.len()));
        let held = pool.len() / w;
        let n = self.context_size.min(held);
        (0..count)
            .filter_map(|_| {
                let mut rows = Vec::with_capacity(n * w);
                for _ in 0..n {
                    let i = rng.random_range(0..held);
                    rows.extend_from_slice(&pool[i * w..(i + 1) * w]);
                }
                let q = self.encoder.forward(Tensor::<3>::from_data(TensorData::new(rows, [1, n, w]), &self.device));
                q.mean.into_data().try_into_vec::<f32>().ok()
            })
            .collect()
    }
}

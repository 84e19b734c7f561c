//! Meta-test agents over skills: a copy of π_h, Q_h and λ per test task with e fixed, fine-tuned on the task's high-level transitions.

use burn::tensor::{Tensor, TensorData};
use sisl_nets::KlCoefficient;

use super::{PolicyService, TaskAgents};
use crate::buffer::TransitionRing;
use crate::clock::check_interrupt;

use crate::clock::{Arrived, Clock};
use crate::report::UpdateMetrics;
use crate::sac::{HighLevelSac, SacBatch, SacSettings};

/// Per test task: π_h, Q_h, Q̄_h and λ, its buffer, and its fixed latent e.
pub struct HighAgents {
    sacs: Vec<HighLevelSac>,
    buffers: Vec<TransitionRing>,
    latents: Vec<Vec<f32>>,
}

impl HighAgents {
    /// SiMPL, SISL: a copy of the meta-trained π_h and Q_h per task (fresh Adam), λ starting from
    /// the meta-trained value, e fixed at `latents[task]`.
    pub fn from_meta_trained(c: &Clock, meta: &HighLevelSac, latents: Vec<Vec<f32>>) -> Self {
        let (hl, mt) = (&c.config.high_level, &c.config.meta_test);
        let settings = SacSettings { gamma: hl.gamma, tau: hl.tau, lr: hl.lr, kl_clip: mt.kl_clip };
        let alpha = || KlCoefficient::new(meta.alpha.value(), mt.target_kl, hl.coefficient_lr);
        let sacs = latents.iter().map(|_| meta.fork(alpha(), settings)).collect();
        Self::new(c, sacs, latents)
    }

    /// SPiRL: a freshly initialised π_h, Q_h, λ per task; e is fixed at 0, so π_h(z | s) in effect.
    pub fn from_scratch(c: &Clock, n_tasks: usize) -> Self {
        let (hl, mt) = (&c.config.high_level, &c.config.meta_test);
        let settings = SacSettings { gamma: hl.gamma, tau: hl.tau, lr: hl.lr, kl_clip: mt.kl_clip };
        let alpha = || KlCoefficient::new(hl.policy_kl_init, mt.target_kl, hl.coefficient_lr);
        let latents = vec![vec![0.0; hl.net.e_dim]; n_tasks];
        let sacs = (0..n_tasks).map(|_| HighLevelSac::fresh(&c.config, c.dims, &c.device).fork(alpha(), settings)).collect();
        Self::new(c, sacs, latents)
    }

    fn new(c: &Clock, sacs: Vec<HighLevelSac>, latents: Vec<Vec<f32>>) -> Self {
        let buffers = latents.iter().map(|_| TransitionRing::new(c.layout, c.config.meta_test.buffer_size)).collect();
        HighAgents { sacs, buffers, latents }
    }
}

impl TaskAgents for HighAgents {
    fn service(&self) -> PolicyService {
        PolicyService::High
    }

    fn latents(&self) -> &[Vec<f32>] {
        &self.latents
    }

    fn weights(&self) -> Vec<Vec<u8>> {
        self.sacs.iter().map(|s| sisl_nets::weights::to_bytes(&s.policy)).collect()
    }

    fn observe(&mut self, task: usize, episode: &Arrived) -> usize {
        let buffer = &mut self.buffers[task];
        let w = buffer.layout().width();
        for r in episode.rows.chunks(w) {
            buffer.push(r);
        }
        episode.rows.len().div_ceil(w)
    }

    /// `updates_per_transition` updates per new high-level transition (rounded up), each on a
    /// `meta_test.batch_size` batch of the task's buffer with its e.
    fn fine_tune(&mut self, l: &mut Clock, new_rows: &[usize]) -> anyhow::Result<(UpdateMetrics, usize)> {
        let mt = l.config.meta_test.clone();
        let layout = l.layout;
        let e_dim = l.config.high_level.net.e_dim;
        let mut m = UpdateMetrics::default();
        let mut n_updates = 0;
        for (task, &new) in new_rows.iter().enumerate() {
            let k = (mt.updates_per_transition * new as f64).ceil() as usize;
            let e_rows: Vec<f32> = self.latents[task].iter().copied().cycle().take(mt.batch_size * e_dim).collect();
            let e = Tensor::<2>::from_data(TensorData::new(e_rows, [mt.batch_size, e_dim]), &l.device);
            for _ in 0..k {
                check_interrupt()?;
                let mut rows = Vec::new();
                self.buffers[task].sample_into(mt.batch_size, &mut l.rng, &mut rows);
                let b = SacBatch::from_rows(rows, layout.state, layout.z, &l.device);
                m.add((self.sacs[task].update_fixed(&b, e.clone(), &l.skills), 0.0));
                n_updates += 1;
            }
        }
        m.finish(n_updates);
        Ok((m, n_updates))
    }
}

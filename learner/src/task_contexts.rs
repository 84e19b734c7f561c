//! What the context-based meta-learners (SiMPL, SISL, PEARL) share: per-task RL and encoder buffers, the Set Transformer task encoder q_e with its β_e, latents drawn from it, the episode orders of a context iteration, and an update's batch of tasks.

use std::collections::BTreeSet;
use std::path::Path;

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Distribution, Tensor, TensorData};
use rand::RngExt;
use rand_distr::StandardNormal;
use sisl_nets::weights::load_bytes;
use sisl_nets::{NetsError, TaskEncoder};
use sisl_protocol::{EpisodeOrder, EpisodeSet, PolicyKind};

use sisl_config::high_level::RolloutContext;

use crate::buffer::{RowLayout, TransitionRing};
use crate::checkpoint::{self, LearnerState, LearnerWeights};
use crate::clock::Clock;
use crate::encoder_kl::EncoderKl;
use crate::sac::SacBatch;
use crate::task_batch::{TaskBatch, TaskGroup, TaskRows};
use crate::test_agents::{PolicyService, posterior_means};

/// The task encoder, its optimizer and β_e, and per training task an RL buffer and an encoder
/// buffer (the prior-e episodes' transitions, what contexts are drawn from).
pub struct TaskContexts {
    pub encoder: TaskEncoder,
    encoder_optim: ModuleOptimizer,
    pub beta: EncoderKl,
    pub rl: Vec<TransitionRing>,
    pub enc: Vec<TransitionRing>,
    layout: RowLayout,
    capacity: usize,
    /// This iteration's prior-e episodes (their rows feed the encoder buffers too).
    prior_ids: BTreeSet<u64>,
    /// Rows this iteration added to the RL buffers.
    new_rows: usize,
}

impl TaskContexts {
    /// A freshly initialised encoder over the clock's row layout, and empty buffers of `capacity`
    /// rows for each of `tasks` training tasks.
    pub fn new(c: &Clock, tasks: usize, capacity: usize) -> Self {
        let hl = &c.config.high_level;
        TaskContexts {
            encoder: hl.encoder.init(c.layout.width(), hl.net.e_dim, &c.device),
            encoder_optim: AdamConfig::new().init(),
            beta: EncoderKl::new(hl, tasks),
            rl: (0..tasks).map(|_| TransitionRing::new(c.layout, capacity)).collect(),
            enc: (0..tasks).map(|_| TransitionRing::new(c.layout, capacity)).collect(),
            layout: c.layout,
            capacity,
            prior_ids: BTreeSet::new(),
            new_rows: 0,
        }
    }

    pub fn tasks(&self) -> usize {
        self.rl.len()
    }

    /// The RL buffers start over (SISL's refresh).
    pub fn clear_rl(&mut self) {
        self.rl = (0..self.rl.len()).map(|_| TransitionRing::new(self.layout, self.capacity)).collect();
    }

    /// e ~ q_e(· | c) with c up to `context_size` of the task's encoder transitions, drawn at random
    /// (`rollout_context = "sampled"`) or the newest; e ~ N(0, I) while it has none.
    pub fn latent(&self, c: &mut Clock, task: usize) -> Vec<f32> {
        if self.enc[task].is_empty() {
            return c.prior_latent();
        }
        let n = c.config.high_level.context_size;
        let w = c.layout.width();
        let rows = match c.config.high_level.rollout_context {
            RolloutContext::Newest => self.enc[task].newest(n),
            RolloutContext::Sampled => {
                let mut rows = Vec::with_capacity(n * w);
                self.enc[task].sample_into(n.min(self.enc[task].len()), &mut c.rng, &mut rows);
                rows
            }
        };
        let m = rows.len() / w;
        let model = self.encoder.valid();
        let device = c.device.clone().without_autodiff();
        let ctx = Tensor::<3>::from_data(TensorData::new(rows, [1, m, w]), &device);
        let q = model.forward(ctx);
        let eps: Vec<f32> = (0..c.config.high_level.net.e_dim).map(|_| c.rng.sample(StandardNormal)).collect();
        let mean = q.mean.into_data().try_into_vec::<f32>().expect("the encoder's mean is f32");
        let std = q.log_std.exp().into_data().try_into_vec::<f32>().expect("the encoder's std is f32");
        mean.iter().zip(&std).zip(&eps).map(|((m, s), e)| m + s * e).collect()
    }

    /// SiMPL's episodes of an iteration, the tasks in index order: per task one with e ~ N(0, I)
    /// (its transitions feed the task's encoder buffer too) and one with e ~ q_e(· | c), under
    /// `policy`. Starts the iteration's count of new rows.
    pub fn orders(&mut self, c: &mut Clock, mut tasks: Vec<usize>, policy: PolicyKind) -> Vec<EpisodeOrder> {
        tasks.sort_unstable();
        let mut episodes = Vec::new();
        let mut prior_ids = BTreeSet::new();
        for task in tasks {
            let latent = c.prior_latent();
            let o = c.order(policy, EpisodeSet::Train, task, latent, true, 0);
            prior_ids.insert(o.episode);
            episodes.push(o);
            let latent = self.latent(c, task);
            episodes.push(c.order(policy, EpisodeSet::Train, task, latent, true, 0));
        }
        self.prior_ids = prior_ids;
        self.new_rows = 0;
        episodes
    }

    /// Stores `rows` of `episode` of `task` in its RL buffer, and in its encoder buffer when the
    /// episode ran with e ~ N(0, I).
    pub fn push(&mut self, episode: u64, task: usize, rows: &[f32]) {
        let prior = self.prior_ids.contains(&episode);
        for r in rows.chunks(self.layout.width()) {
            self.rl[task].push(r);
            if prior {
                self.enc[task].push(r);
            }
            self.new_rows += 1;
        }
    }

    /// Whether `episode` of this iteration's orders runs with e ~ N(0, I) (the others: e ~ q_e(·|c)).
    pub fn is_prior(&self, episode: u64) -> bool {
        self.prior_ids.contains(&episode)
    }

    /// Rows the iteration's episodes added to the RL buffers so far.
    pub fn new_rows(&self) -> usize {
        self.new_rows
    }

    /// Draws an update's tasks, their contexts and rows, and every noise the update needs.
    pub(crate) fn task_batch(&self, c: &mut Clock) -> TaskBatch {
        let hl = c.config.high_level.clone();
        let tasks = self.pick_tasks(c);
        let w = c.layout.width();
        let mut groups = Vec::new();
        let mut rows_all = Vec::new();
        let mut task_ids = Vec::new();
        let mut offset = 0;
        for (tasks, context, posterior) in [(&tasks[0], hl.prior_context_size, false), (&tasks[1], hl.context_size, true)] {
            if tasks.is_empty() {
                continue;
            }
            let mut ctx = Vec::new();
            let mut rows = Vec::new();
            for &t in tasks {
                self.enc[t].sample_into(context, &mut c.rng, &mut ctx);
                self.rl[t].sample_into(hl.batch_size, &mut c.rng, &mut rows);
            }
            let sets = Tensor::<3>::from_data(TensorData::new(ctx, [tasks.len(), context, w]), &c.device);
            groups.push(TaskGroup { offset, count: tasks.len(), sets, posterior });
            offset += tasks.len();
            rows_all.extend(rows);
            task_ids.extend_from_slice(tasks);
        }
        let batch = SacBatch::from_rows(rows_all.clone(), c.layout.state, c.layout.z, &c.device);
        let n = batch.s.dims()[0];
        let normal = |cols: usize| Tensor::<2>::random([n, cols], Distribution::Normal(0.0, 1.0), &c.device);
        let rows = TaskRows { eps_e: normal(hl.net.e_dim), noise2: normal(c.layout.z), noise: normal(c.layout.z), batch };
        let betas = task_ids.iter().map(|&t| self.beta.of(t)).collect();
        TaskBatch { groups, rows, raw_rows: rows_all, per_task: hl.batch_size, task_ids, betas }
    }

    /// The tasks of one update: the prior group's (short contexts) and the posterior group's.
    fn pick_tasks(&self, c: &mut Clock) -> [Vec<usize>; 2] {
        let hl = &c.config.high_level;
        let ready: Vec<usize> = (0..self.rl.len()).filter(|&t| !self.rl[t].is_empty() && !self.enc[t].is_empty()).collect();
        let rng = &mut c.rng;
        let mut pick = |k: usize| -> Vec<usize> { (0..k).map(|_| ready[rng.random_range(0..ready.len())]).collect() };
        [pick(hl.prior_tasks), pick(hl.posterior_tasks)]
    }

    /// The encoder's step from its gradients, and β_e's from the update's `(task, KL)` pairs.
    pub fn step_encoder(&mut self, lr: f64, params: GradientsParams, kls: &[(usize, f64)]) {
        self.encoder = self.encoder_optim.step(lr, self.encoder.clone(), params);
        self.beta.update(kls);
    }

    /// The encoder's weights and β_e from a checkpoint (`load` says which file failed).
    pub fn restore(&mut self, w: &LearnerWeights, state: &LearnerState, load: impl Fn(NetsError) -> anyhow::Error) -> anyhow::Result<()> {
        self.encoder = load_bytes(self.encoder.clone(), &w.encoder).map_err(load)?;
        if state.beta.len() != self.beta.len() {
            anyhow::bail!(
                "the checkpoint holds {} encoder β_e, this run's high_level.encoder_kl_per_task needs {}",
                state.beta.len(),
                self.beta.len()
            );
        }
        self.beta = state.beta.clone();
        Ok(())
    }

    /// Meta-test's latents: context episodes under the meta-trained `policy` (slot 0 of
    /// `service`), then each test task's posterior mean ([`posterior_means`]).
    pub fn test_latents(&self, c: &mut Clock, n_tasks: usize, service: PolicyService, policy: &[u8]) -> anyhow::Result<Vec<Vec<f32>>> {
        posterior_means(c, &self.encoder, self.beta.mean(), n_tasks, service, policy)
    }

    /// Writes the RL and encoder buffers into the checkpoint directory `dir`.
    pub fn save_buffers(&self, dir: &Path) -> std::io::Result<()> {
        checkpoint::save_buffers(dir, &self.rl.iter().chain(&self.enc).collect::<Vec<_>>())
    }

    /// Reads what [`Self::save_buffers`] wrote.
    pub fn load_buffers(&mut self, dir: &Path) -> anyhow::Result<()> {
        let tasks = self.rl.len();
        let mut buffers = checkpoint::load_buffers(dir, self.layout, self.capacity, 2 * tasks)?;
        self.enc = buffers.split_off(tasks);
        self.rl = buffers;
        Ok(())
    }
}

/// Updates of a context-based meta-learner for an iteration's `new_rows` buffer rows counted as
/// `new_transitions`: `reuse_rate` · transitions / (tasks per update · batch), at least one when
/// anything arrived.
pub fn context_updates(config: &sisl_config::Config, new_rows: usize, new_transitions: usize) -> usize {
    let hl = &config.high_level;
    let tasks_per_update = hl.prior_tasks + hl.posterior_tasks;
    if new_rows == 0 { 0 } else { (hl.reuse_rate * new_transitions / (tasks_per_update * hl.batch_size)).max(1) }
}

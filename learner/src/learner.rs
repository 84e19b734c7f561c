//! The learner's state (networks, optimizers, per-task buffers), its latents and episode orders, collection in episode-id order, one KL-regularised SAC update with the task encoder trained through the critic, the metrics log and checkpoints.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use burn::module::Module;
use burn::optim::{AdamConfig, ModuleOptimizer};
use burn::tensor::{Device, Tensor, TensorData};
use rand::RngExt;
use rand_distr::StandardNormal;
use sisl_config::metrics_csv::MetricsCsv;
use sisl_config::{Algo, Config};
use sisl_envs::dataset::OnlineTrajectory;
use sisl_envs::rng::{SislRng, seeded};
use sisl_nets::{GradShards, KlCoefficient, SkillModel, TaskEncoder, TwinQ};
use sisl_protocol::{EpisodeOrder, PolicyKind, TrajectoryDims, WorkOrder};

use crate::buffer::{HlBuffer, HlLayout};
use crate::checkpoint::{self, LearnerState, LearnerWeights};
use crate::imp_sac::ImpSac;
use crate::improvement::{Improvement, flat_sac};
use crate::io::{Collected, LearnerIo};
use crate::report::{UpdateMetrics, improvement_cells, report_progress};
use crate::sac::{HighLevelSac, SacSettings};
use crate::transitions::{high_level_rows, low_level_rows, online_trajectory};

/// A collected episode.
pub struct Arrived {
    pub episode: u64,
    pub result: EpisodeResult,
    /// [`PolicyKind`] as a number.
    pub policy: u32,
    /// High-level rows `[s, z, Σr, done, s']` (π_h episodes).
    pub rows: Vec<f32>,
    /// SISL runs: the low-level rows `[s, a, r, done, s']` and the trajectory `B_on` is offered.
    pub low: Option<(Vec<f32>, OnlineTrajectory)>,
}

/// One episode's outcome, for `returns.csv`.
#[derive(Debug, Clone, Copy)]
pub struct EpisodeResult {
    pub task: u32,
    pub ret: f32,
    pub success: bool,
    /// [`PolicyKind`] as a number.
    pub policy: u32,
}

/// Everything the learner holds.
pub struct Learner {
    pub config: Config,
    pub dims: TrajectoryDims,
    pub layout: HlLayout,
    pub device: Device,
    pub skills: SkillModel,
    pub skill_version: u64,
    pub sac: HighLevelSac,
    pub encoder: TaskEncoder,
    pub(crate) encoder_optim: ModuleOptimizer,
    pub beta: KlCoefficient,
    pub(crate) rl: Vec<HlBuffer>,
    pub(crate) enc: Vec<HlBuffer>,
    pub rng: SislRng,
    /// The meta-training update's gradient shards (`run.threads` of them).
    pub(crate) shards: GradShards,
    pub io: LearnerIo,
    pub actors: usize,
    /// Ids of the actors alive at the end of the last collection; orders go to them.
    pub live: Vec<u32>,
    pub iteration: usize,
    pub episodes: u64,
    pub updates: u64,
    pub run_dir: PathBuf,
    pub metrics: MetricsCsv,
    pub returns: std::fs::File,
    pub started: Instant,
    /// SISL's π_imp, `B_imp`, `B_on` and R̂ (None for SiMPL).
    pub improvement: Option<Improvement>,
    /// PEARL's flat policy π(a | s, e) and its critics (None for the skill methods, whose π_h is `sac`).
    pub flat: Option<ImpSac>,
    /// SISL: the refresh after `iteration` has been asked for and its skills not taken in yet.
    pub refresh_due: bool,
}

impl Learner {
    /// A fresh learner (networks seeded by the run seed).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        config: Config,
        dims: TrajectoryDims,
        train_tasks: usize,
        skills: SkillModel,
        skill_version: u64,
        io: LearnerIo,
        actors: usize,
        run_dir: PathBuf,
        metrics: MetricsCsv,
        returns: std::fs::File,
    ) -> Self {
        let device = config.run.device.training();
        device.seed(config.run.seed);
        let hl = &config.high_level;
        let algo = config.run.algo;
        // The buffers and the task encoder hold high-level transitions `[s, z, Σr, done, s']`, or
        // in PEARL low-level ones `[s, a, r, done, s']`.
        let layout = HlLayout { state: dims.state, z: if algo.uses_skills() { dims.z } else { dims.action } };
        let e = hl.net.e_dim;
        let tasks = train_tasks;
        let improvement = (algo == Algo::Sisl).then(|| Improvement::new(&config, dims, tasks, &device));
        let intrinsic = if algo.flat_rnd() { config.sisl.imp.intrinsic } else { 0.0 };
        let flat = (algo.meta_trains() && !algo.uses_skills()).then(|| flat_sac(&config, dims, e, intrinsic, 0.0, &device));
        let buffer_size = buffer_capacity(&config);
        Learner {
            improvement,
            flat,
            refresh_due: false,
            layout,
            skills: skills.no_grad(),
            skill_version,
            sac: fresh_sac(&config, dims, &device),
            encoder: hl.encoder.init(layout.width(), e, &device),
            encoder_optim: AdamConfig::new().init(),
            beta: KlCoefficient::new(hl.encoder_kl_init, hl.encoder_target_kl, hl.coefficient_lr),
            rl: (0..tasks).map(|_| HlBuffer::new(layout, buffer_size)).collect(),
            enc: (0..tasks).map(|_| HlBuffer::new(layout, buffer_size)).collect(),
            rng: seeded(config.run.seed, 0x1ea2),
            shards: GradShards::new(config.run.threads),
            io,
            actors,
            live: (0..actors as u32).collect(),
            iteration: 0,
            episodes: 0,
            updates: 0,
            run_dir,
            metrics,
            returns,
            started: Instant::now(),
            dims,
            device,
            config,
        }
    }

    /// Later orders go to the actors alive now (a dead one dropped, a restarted one back); kept as
    /// they are when no named actor node is seen.
    pub fn refresh_live_actors(&mut self) {
        let live: Vec<u32> = self.io.live_actors().into_iter().collect();
        if !live.is_empty() {
            self.live = live;
        }
    }

    pub fn timeout(&self) -> Duration {
        Duration::from_secs_f64(self.config.run.episode_timeout_s)
    }

    /// A latent drawn from N(0, I).
    pub fn prior_latent(&mut self) -> Vec<f32> {
        (0..self.config.high_level.net.e_dim).map(|_| self.rng.sample(StandardNormal)).collect()
    }

    /// An episode order for `task`; actors are assigned by task so each keeps its tasks.
    pub fn order(&mut self, task_set: u32, task: usize, latent: Vec<f32>, stochastic: bool, slot: u32) -> EpisodeOrder {
        self.episodes += 1;
        let seed = self.rng.random::<u64>();
        EpisodeOrder {
            episode: self.episodes,
            actor: self.live[task % self.live.len()],
            task_set,
            task: task as u32,
            seed,
            latent,
            stochastic,
            slot,
            policy: PolicyKind::High as u32,
        }
    }

    /// e ~ q_e(· | c) with c the task's newest `context_size` encoder transitions.
    pub(crate) fn posterior_latent(&mut self, task: usize) -> Vec<f32> {
        let n = self.config.high_level.context_size;
        let rows = self.enc[task].newest(n);
        let m = rows.len() / self.layout.width();
        let model = self.encoder.valid();
        let device = self.device.clone().without_autodiff();
        let ctx = Tensor::<3>::from_data(TensorData::new(rows, [1, m, self.layout.width()]), &device);
        let q = model.forward(ctx);
        let eps: Vec<f32> = (0..self.config.high_level.net.e_dim).map(|_| self.rng.sample(StandardNormal)).collect();
        let mean = q.mean.into_data().try_into_vec::<f32>().unwrap_or_default();
        let std = q.log_std.exp().into_data().try_into_vec::<f32>().unwrap_or_default();
        mean.iter().zip(&std).zip(&eps).map(|((m, s), e)| m + s * e).collect()
    }

    /// Writes the episode ids of the learner's `B_on` copies (SISL), to compare with the skill-trainer's.
    pub fn write_online_digest(&self) -> anyhow::Result<()> {
        if let Some(imp) = &self.improvement {
            let ids: Vec<Vec<u64>> = imp.online.iter().map(sisl_envs::dataset::OnlineBuffer::episode_ids).collect();
            std::fs::write(self.run_dir.join("online-learner.json"), serde_json::to_vec(&ids)?)?;
        }
        Ok(())
    }

    /// Sends `order` and returns its episodes — outcome and high-level rows — in episode-id order
    /// once all have arrived: not in arrival order, so that the buffers (and the whole run) do
    /// not depend on how many actors there are or how fast each is.
    pub fn collect_in_order(&mut self, order: WorkOrder) -> anyhow::Result<(Collected, Vec<Arrived>)> {
        let (layout, horizon, action) = (self.layout, self.dims.horizon, self.dims.action);
        // SISL (π_imp, B_on) and SAC (flat policies) learn from the low-level rows.
        let low_level = self.improvement.is_some() || !self.config.run.algo.uses_skills();
        let mut arrived = std::collections::BTreeMap::new();
        let collected = self.io.run_order(order, self.timeout(), |t| {
            let h = t.header();
            let mut rows = Vec::new();
            let high = h.policy == PolicyKind::High as u32;
            if high {
                high_level_rows(t, layout, horizon, action, &mut rows);
            }
            let low = low_level.then(|| {
                let mut low = Vec::new();
                if !high {
                    low_level_rows(t, layout.state, action, &mut low);
                }
                (low, online_trajectory(t, layout.state, action))
            });
            let result = EpisodeResult { task: h.task, ret: h.ret, success: h.terminated == 1, policy: h.policy };
            arrived.insert(h.episode, Arrived { episode: h.episode, result, policy: h.policy, rows, low });
        })?;
        self.refresh_live_actors();
        Ok((collected, arrived.into_values().collect()))
    }

    /// Writes the metrics row, the per-episode returns and the progress line.
    #[allow(clippy::too_many_arguments)]
    pub fn log(
        &mut self,
        phase: &str,
        iteration: usize,
        results: &[EpisodeResult],
        m: &UpdateMetrics,
        updates: usize,
        env_steps: usize,
        collect_s: f64,
        update_s: f64,
        lag: f64,
    ) -> anyhow::Result<()> {
        use std::io::Write;
        let imp = PolicyKind::Improvement as u32;
        let (imp_results, high): (Vec<EpisodeResult>, Vec<EpisodeResult>) = results.iter().partition(|r| r.policy == imp);
        // The return of π_h's episodes; in SAC runs, where only flat policies act, theirs.
        let high = if high.is_empty() { imp_results.clone() } else { high };
        let n = high.len().max(1) as f64;
        let ret = high.iter().map(|r| r.ret as f64).sum::<f64>() / n;
        let success = high.iter().filter(|r| r.success).count() as f64 / n;
        let steps_per_s = env_steps as f64 / collect_s.max(1e-9);
        let updates_per_s = updates as f64 / update_s.max(1e-9);
        self.metrics.labeled_row(
            phase,
            &[
                iteration as f64,
                high.len() as f64,
                ret,
                success,
                m.sac.critic_loss,
                m.sac.policy_loss,
                m.sac.q_mean,
                m.sac.kl,
                m.sac.alpha,
                self.beta.value(),
                m.encoder_kl,
                updates as f64,
                env_steps as f64,
                steps_per_s,
                updates_per_s,
                lag,
                self.io.rejected() as f64,
                self.started.elapsed().as_secs_f64(),
            ]
            .into_iter()
            .chain(improvement_cells(m.improvement.as_ref(), mean_return(&imp_results), self.skill_version))
            .collect::<Vec<f64>>(),
        )?;
        for r in results {
            let policy = if r.policy == imp { "imp" } else { "high" };
            writeln!(self.returns, "{phase},{iteration},{},{},{},{policy}", r.task, r.ret, r.success as u8)?;
        }
        let of = if phase == "train" { self.config.run.iterations } else { self.config.meta_test.iterations };
        report_progress(phase, iteration, of, ret, success, steps_per_s, updates_per_s);
        Ok(())
    }

    fn weights(&self) -> LearnerWeights {
        let [policy, critic, target] = match &self.flat {
            Some(f) => {
                use sisl_nets::weights::to_bytes;
                [to_bytes(&f.policy), to_bytes(&f.critic), to_bytes(&f.target)]
            }
            None => self.sac.to_bytes(),
        };
        LearnerWeights { policy, critic, target, encoder: sisl_nets::weights::to_bytes(&self.encoder) }
    }

    /// Writes `checkpoints/learner/`.
    pub fn checkpoint(&self) -> anyhow::Result<()> {
        let _span = tracing::info_span!("checkpoint").entered();
        let state = LearnerState {
            iteration: self.iteration,
            alpha: self.flat.as_ref().map_or(self.sac.alpha, |f| f.alpha),
            beta: self.beta,
            policy_version: self.io.policy_version,
            skill_version: self.skill_version,
            episodes: self.episodes,
            updates: self.updates,
            imp_alpha: self.improvement.as_ref().map(|i| i.sac.alpha),
            refresh_due: self.refresh_due,
            reward_steps: self.improvement.as_ref().map(|i| i.reward_steps),
        };
        let dir = sisl_config::run_dir::learner_checkpoint(&self.run_dir);
        std::fs::create_dir_all(&dir)?;
        checkpoint::save_buffers(&dir, &self.rl.iter().chain(&self.enc).collect::<Vec<_>>())?;
        if let Some(imp) = &self.improvement {
            imp.save(&dir)?;
            // The acting skills of this iteration (refreshed ones after a K_iter refresh): what a
            // resumed skill-trainer serves again.
            sisl_envs::atomic_file::write_atomic(
                &dir.join(sisl_config::run_dir::ACTING_SKILLS),
                &sisl_nets::weights::to_bytes(&self.skills),
            )?;
        }
        checkpoint::save(&dir, &self.weights(), &state)?;
        Ok(())
    }

    /// Continues meta-training from the checkpoint: its networks, coefficients and counters
    /// ([`Self::restore`]) and the buffers it collected; in SISL π_imp, R̂, `B_imp` and `B_on` too,
    /// and R̂ is published again for the skill-trainer's next relabelling. The optimizers' moments
    /// start over.
    pub fn resume(&mut self) -> anyhow::Result<()> {
        let state = self.restore()?;
        let dir = sisl_config::run_dir::learner_checkpoint(&self.run_dir);
        let tasks = self.rl.len();
        let capacity = buffer_capacity(&self.config);
        let mut buffers = checkpoint::load_buffers(&dir, self.layout, capacity, 2 * tasks).map_err(anyhow::Error::msg)?;
        self.enc = buffers.split_off(tasks);
        self.rl = buffers;
        if let Some(imp) = self.improvement.as_mut() {
            let alpha =
                state.imp_alpha.ok_or_else(|| anyhow::anyhow!("{}: the checkpoint has no π_imp (not a SISL run's)", dir.display()))?;
            imp.load(&dir, alpha).map_err(anyhow::Error::msg)?;
            // A checkpoint from before R̂'s step count was kept was written after its pre-training.
            imp.reward_steps = state.reward_steps.unwrap_or(1);
            self.refresh_due = state.refresh_due;
            let bytes = sisl_nets::weights::to_bytes(&imp.reward);
            self.io.publish_reward_model(self.iteration as u64, &bytes)?;
        }
        Ok(())
    }

    /// Loads a checkpoint's networks and coefficients (for meta-test of a finished run); returns
    /// its state.
    pub fn restore(&mut self) -> anyhow::Result<LearnerState> {
        let dir = sisl_config::run_dir::learner_checkpoint(&self.run_dir);
        let (w, state) = checkpoint::load(&dir).map_err(anyhow::Error::msg)?;
        let load = |e: sisl_nets::NetsError| anyhow::anyhow!("checkpoint {}: {e}", dir.display());
        if let Some(f) = self.flat.as_mut() {
            f.policy = sisl_nets::weights::load_bytes(f.policy.clone(), &w.policy).map_err(load)?;
            f.critic = sisl_nets::weights::load_bytes(f.critic.clone(), &w.critic).map_err(load)?;
            f.target = sisl_nets::weights::load_bytes(f.target.clone(), &w.target).map_err(load)?.no_grad();
            f.alpha = state.alpha;
        } else {
            self.sac.policy = sisl_nets::weights::load_bytes(self.sac.policy.clone(), &w.policy).map_err(load)?;
            self.sac.critic = sisl_nets::weights::load_bytes(self.sac.critic.clone(), &w.critic).map_err(load)?;
            self.sac.target = sisl_nets::weights::load_bytes(self.sac.target.clone(), &w.target).map_err(load)?.no_grad();
            self.sac.alpha = state.alpha;
        }
        self.encoder = sisl_nets::weights::load_bytes(self.encoder.clone(), &w.encoder).map_err(load)?;
        self.beta = state.beta;
        self.iteration = state.iteration;
        self.episodes = state.episodes;
        self.updates = state.updates;
        Ok(state)
    }
}

/// Transitions per task of the RL and encoder buffers: high-level ones, or in PEARL env steps
/// (sized like π_imp's buffers).
fn buffer_capacity(config: &Config) -> usize {
    if config.run.algo.uses_skills() { config.high_level.buffer_size } else { config.sisl.imp.buffer_size }
}

/// π_h, Q_h, Q̄_h and λ freshly initialised.
pub(crate) fn fresh_sac(config: &Config, dims: TrajectoryDims, device: &Device) -> HighLevelSac {
    let hl = &config.high_level;
    let input = dims.state + hl.net.e_dim + dims.z;
    let policy = hl.net.init_policy(dims.state, dims.z, device);
    let critic = TwinQ::new(input, &hl.net.hidden, device);
    let target = TwinQ::new(input, &hl.net.hidden, device);
    let settings = SacSettings { gamma: hl.gamma, tau: hl.tau, lr: hl.lr, kl_clip: hl.kl_clip };
    let alpha = KlCoefficient::new(hl.policy_kl_init, hl.policy_target_kl, hl.coefficient_lr);
    HighLevelSac::new(policy, critic, target, alpha, settings)
}

/// Mean return of `results`, NaN when there are none.
pub(crate) fn mean_return(results: &[EpisodeResult]) -> f64 {
    if results.is_empty() { f64::NAN } else { results.iter().map(|r| r.ret as f64).sum::<f64>() / results.len() as f64 }
}

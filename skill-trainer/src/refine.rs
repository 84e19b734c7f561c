//! The skill-trainer in a SISL run: refines (π_l, q, p) on P_B_off-weighted offline windows mixed with windows of the online buffers by β (Eq. 6), a fixed number of steps per learner iteration, and publishes the refined skills as a new version whenever the learner asks for a refresh.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Context;
use sisl_config::metrics_csv::{MetricsCsv, keep_rows};
use sisl_config::role::RoleSetup;
use sisl_config::run_dir::{ACTING_SKILLS, ONLINE_BUFFERS, RunDir, learner_checkpoint, learner_progress};
use sisl_config::{Ablation, Config};
use sisl_core::replay::load_online_buffers;
use sisl_core::rng::{SislRng, seeded};
use sisl_envs::TaskSet;
use sisl_envs::dataset::{OfflineDataset, offline_start};
use sisl_nets::weights::load_bytes;
use sisl_nets::{RewardModel, SkillBatch};
use sisl_protocol::{BlobKind, BlobSubscriber, Control, EpisodeSet, MAX_ACTORS, TrajectorySubscriber, shutdown};

use crate::broadcast::SkillBroadcaster;
use crate::checkpoint::{self, CheckpointState};
use crate::online::OnlineCopies;
use crate::refine_checkpoint::{self, RefinementState};
use crate::relabel::{OfflinePriorities, Score, mixing_weight};
use crate::serve::LearnerWatch;
use crate::trainer::{SkillTrainer, StepMetrics};

/// Columns of `skills-online.csv`, one row per learner iteration.
const COLUMNS: &[&str] = &[
    "iteration",
    "step",
    "beta",
    "online_return",
    "offline_return",
    "online_windows",
    "offline_windows",
    "loss",
    "recon",
    "kl_q",
    "kl_prior",
    "version",
    "recon_online",
    "recon_online_initial",
    // The skill-trainer's own CPU seconds since it started (the refinement's compute, App. D).
    "cpu_s",
];

/// Windows of `B_on`'s online trajectories each iteration's row scores the skills on.
const PROBE_WINDOWS: usize = 256;

/// What one refinement step reports: β, the windows taken from `B_on` and from `B_off`, the loss
/// terms (NaN for a step that had no windows to take and did not train).
type Step = (f64, usize, usize, StepMetrics);

/// Everything the refinement holds.
struct Refiner {
    config: Config,
    trainer: SkillTrainer,
    dataset: OfflineDataset,
    priorities: OfflinePriorities,
    online: OnlineCopies,
    /// R̂ by the learner iteration that trained it (the blob's step), the newest few.
    rewards: BTreeMap<u64, RewardModel>,
    reward_sub: BlobSubscriber,
    reward_template: RewardModel,
    rng: SislRng,
    run_dir: PathBuf,
    /// The pre-trained skills the refinement started from (what `recon_online_initial` scores).
    initial: sisl_nets::SkillModel,
    /// The steps of the newest work order read (`sisl.budget`; before any,
    /// `skill_steps_per_iteration`): what an iteration whose order was never read takes.
    budget: usize,
}

impl Refiner {
    /// One step of Eq. 6 on a batch split (1 − β) : β between P_B_off and the online buffers;
    /// returns (β, windows taken from B_on and from B_off, the step's loss terms).
    fn step(&mut self) -> Step {
        let c = &self.config.sisl;
        let h = self.trainer.model().config().horizon;
        let n = self.config.skills.batch_size;
        let beta = if c.has(Ablation::NoOnline) {
            0.0
        } else if c.has(Ablation::NoOffline) {
            1.0
        } else {
            mixing_weight(self.online.mean_return(), self.priorities.mean(), c.temperature)
        };
        let (sd, ad) = (self.dataset.obs_dim, self.dataset.act_dim);
        if c.has(Ablation::NoOffline) {
            // The skills ignore B_off: windows of the online trajectories only (not the offline
            // episodes B_on started from), and no step until an online policy has found one.
            let (s, a) = self.online.sample_online_windows(n, h, &mut self.rng);
            if a.is_empty() {
                return (beta, 0, 0, StepMetrics::skipped());
            }
            let batch = SkillBatch::from_windows(s, a, self.trainer.model().config(), self.trainer.device());
            return (beta, n, 0, self.trainer.step(&batch));
        }
        let (mut s, mut a) = self.online.sample_windows(((beta * n as f64).round() as usize).min(n), h, &mut self.rng);
        let n_on = a.len() / (h * ad);
        let n_off = n - n_on;
        for start in self.priorities.sample_starts(n_off, c.temperature, c.has(Ablation::UniformOffline), &mut self.rng) {
            s.extend_from_slice(&self.dataset.observations[start * sd..(start + h) * sd]);
            a.extend_from_slice(&self.dataset.actions[start * ad..(start + h) * ad]);
        }
        let batch = SkillBatch::from_windows(s, a, self.trainer.model().config(), self.trainer.device());
        (beta, n_on, n_off, self.trainer.step(&batch))
    }

    /// Reconstruction MSE of the refining skills and of the pre-trained ones on the same
    /// [`PROBE_WINDOWS`] windows of `B_on`'s online trajectories, drawn from a stream of their own
    /// (the refinement's draws stay as they are); NaN without online windows.
    fn online_recon(&self, iteration: u32) -> (f64, f64) {
        let h = self.trainer.model().config().horizon;
        let mut rng = seeded(self.config.run.seed, 0x5eed_0003 + ((iteration as u64) << 32));
        let (s, a) = self.online.sample_online_windows(PROBE_WINDOWS, h, &mut rng);
        if a.is_empty() {
            return (f64::NAN, f64::NAN);
        }
        let device = self.trainer.device().clone().without_autodiff();
        let batch = SkillBatch::from_windows(s, a, self.trainer.model().config(), &device);
        self.trainer.reconstruction_mse_against(&self.initial, &batch)
    }

    /// Takes in the reward models that arrived.
    fn poll_reward_model(&mut self) -> anyhow::Result<()> {
        while let Some(b) = self.reward_sub.try_receive()? {
            let m = load_bytes(self.reward_template.clone(), &b.bytes)
                .map_err(|e| anyhow::anyhow!("reward model v{}: {e}", b.header.version))?;
            self.rewards.insert(b.header.step, m);
            while self.rewards.len() > 8 {
                self.rewards.pop_first();
            }
        }
        Ok(())
    }

    /// R̂ as trained in learner iteration `iteration`: the learner publishes it before the next
    /// work order, so it is here or about to be (waited for up to 60 s, then the newest is used) —
    /// which R̂ relabels does not depend on how far behind the skill-trainer runs.
    fn reward_of(&mut self, iteration: u64) -> anyhow::Result<Option<&RewardModel>> {
        let started = std::time::Instant::now();
        while !self.rewards.contains_key(&iteration) && started.elapsed() < Duration::from_secs(60) && !shutdown::requested() {
            self.poll_reward_model()?;
            std::thread::sleep(Duration::from_millis(1));
        }
        if !self.rewards.contains_key(&iteration) {
            eprintln!("warning: skill-trainer: no reward model of iteration {iteration}; relabelling with the newest");
        }
        Ok(self.rewards.get(&iteration).or_else(|| self.rewards.values().next_back()))
    }
}

/// Takes the `pending` steps left of `iteration` and writes its row.
fn finish_steps(r: &mut Refiner, pending: &mut usize, metrics: &mut MetricsCsv, iteration: u32, version: u64) -> anyhow::Result<()> {
    while *pending > 0 {
        let step = r.step();
        *pending -= 1;
        if *pending == 0 {
            iteration_done(metrics, r, iteration, step, version)?;
        }
    }
    Ok(())
}

/// Finishes the steps of `iteration`, then does those of every later iteration up to `through`
/// whose work order this skill-trainer never read (a resumed run whose refinement checkpoint is
/// behind the learner's checkpoint), on the buffers as they are, the last budget it was told each.
fn catch_up(
    r: &mut Refiner,
    pending: &mut usize,
    metrics: &mut MetricsCsv,
    iteration: &mut u32,
    through: u32,
    version: u64,
) -> anyhow::Result<()> {
    finish_steps(r, pending, metrics, *iteration, version)?;
    for missed in *iteration + 1..=through {
        *pending = r.budget;
        finish_steps(r, pending, metrics, missed, version)?;
        *iteration = missed;
    }
    Ok(())
}

/// An iteration's steps are done: its `skills-online.csv` row, from its last step, and at the
/// learner's checkpoint cadence a refinement checkpoint.
fn iteration_done(metrics: &mut MetricsCsv, r: &Refiner, iteration: u32, (beta, n_on, n_off, m): Step, version: u64) -> anyhow::Result<()> {
    let g_on = r.online.mean_return().unwrap_or(f64::NAN);
    let (recon_online, recon_initial) = r.online_recon(iteration);
    metrics.row(&[
        iteration as f64,
        r.trainer.steps() as f64,
        beta,
        g_on,
        r.priorities.mean(),
        n_on as f64,
        n_off as f64,
        m.loss,
        m.recon,
        m.kl_q,
        m.kl_prior,
        version as f64,
        recon_online,
        recon_initial,
        sisl_core::cpu::cpu_seconds(sisl_core::cpu::Who::Process),
    ])?;
    if iteration > 0 && (iteration as usize).is_multiple_of(r.config.run.checkpoint_every) {
        let _span = tracing::info_span!("refine_checkpoint").entered();
        let state = RefinementState { iteration, steps: r.trainer.steps(), cursor: r.priorities.cursor() };
        let (model, optim) = (r.trainer.model_bytes(), r.trainer.optimizer_bytes());
        refine_checkpoint::save(&r.run_dir, state, &model, &optim, &r.priorities.g_hat)?;
    }
    Ok(())
}

/// A resumed run's refinement put back: the learner checkpoint's acting skills served again under
/// their version, its `B_on` copies, and the refining model and Ĝ of the newest refinement
/// checkpoint not beyond it (the pre-trained skills when there is none). Returns the iterations
/// whose refinement is done, the learner's, and the acting version.
fn resume(r: &mut Refiner, broadcaster: &mut SkillBroadcaster, tasks: usize) -> anyhow::Result<(u32, u32, u64)> {
    let progress = learner_progress(&r.run_dir)?;
    let learner = progress.iteration as u32;
    let done = match refine_checkpoint::load_latest(&r.run_dir, learner)? {
        Some(c) => {
            r.trainer.load_model(&c.model).context("refinement checkpoint")?;
            r.trainer.count_from(c.state.steps);
            r.priorities.restore(c.g_hat, c.state.cursor)?;
            c.state.iteration
        }
        None => 0,
    };
    let dir = learner_checkpoint(&r.run_dir);
    let (sd, ad) = (r.dataset.obs_dim, r.dataset.act_dim);
    r.online.buffers = load_online_buffers(&dir.join(ONLINE_BUFFERS), tasks, r.config.sisl.online_capacity, sd, ad)?;
    let path = dir.join(ACTING_SKILLS);
    let acting = std::fs::read(&path).with_context(|| format!("cannot read {}", path.display()))?;
    let model = load_bytes(r.trainer.model().clone(), &acting).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    broadcaster.continue_after(progress.skill_version.saturating_sub(1));
    let version = broadcaster.publish(r.trainer.steps(), &model, &acting)?;
    // Draws of the resumed part differ from those the run began with.
    r.rng = seeded(r.config.run.seed, 0x5eed_0002 + ((done as u64) << 32));
    Ok((done, learner, version))
}

/// Runs the refinement for run `role` from the pre-trained skills in `skills_dir` on `dataset`,
/// writing `skills-online.csv`, `skills/checkpoints/` (the newest published version),
/// `skills/versions/` (every published version) and
/// `online-skill-trainer.json` (the episode ids of its `B_on` copies) into `run_dir`.
pub fn refine_skills(role: &RoleSetup, skills_dir: &Path, dataset: &Path, run_dir: &Path, resumed: bool) -> anyhow::Result<()> {
    let (config, names, run) = (&role.config, &role.names, role.names.run().as_str());
    let (bytes, state) = checkpoint::load(&skills_dir.join("checkpoints"))?;
    let (sd, ad) = (role.spec.obs_dim, role.spec.act_dim);
    let tasks = role.world.num_tasks(TaskSet::Train);
    let mut trainer = SkillTrainer::new(&config.skills, sd, ad);
    trainer.load_model(&bytes).with_context(|| format!("skills of {}", skills_dir.display()))?;
    let ds = crate::run::load_dataset(config, dataset).map_err(|e| anyhow::anyhow!("{e}"))?;
    let c = &config.sisl;
    let infer = burn::tensor::Device::flex();
    let reward_template = c.reward_model.init(sd, ad, tasks, &infer);
    let mut r = Refiner {
        config: config.clone(),
        priorities: OfflinePriorities::new(&ds, config.skills.model.horizon, 1.0),
        online: OnlineCopies::new(
            TrajectorySubscriber::new(&names.trajectories(), role.dims, MAX_ACTORS, names.run().hash())?,
            role.dims,
            tasks,
            c.online_capacity,
            c.online_gamma,
        ),
        rewards: BTreeMap::new(),
        reward_sub: BlobSubscriber::new(&names.reward_model(), BlobKind::RewardModel, &c.reward_model.layout(sd, ad, tasks))?,
        reward_template,
        rng: seeded(config.run.seed, 0x5eed_0002),
        dataset: ds,
        initial: trainer.model().clone(),
        budget: c.skill_steps_per_iteration,
        trainer,
        run_dir: run_dir.to_path_buf(),
    };
    if c.online_from_offline() && !resumed {
        // The learner picks the same episodes from the same file and seed.
        r.online.buffers = offline_start(&r.dataset, tasks, c.online_capacity, config.run.seed);
    }
    let mut control = BlobSubscriber::new(&names.control(), BlobKind::Control, sisl_protocol::CONTROL_LAYOUT)?;
    let mut broadcaster = SkillBroadcaster::new(run, r.trainer.model(), run_dir)?;
    broadcaster.keep_versions(RunDir::new(run_dir).skill_versions());
    let csv = RunDir::new(run_dir).skills_online();
    let (mut iteration, mut version, mut metrics) = if resumed {
        let (done, learner, version) = resume(&mut r, &mut broadcaster, tasks)?;
        keep_rows(&csv, |cells| cells.first().and_then(|c| c.parse::<f64>().ok()).is_some_and(|i| i <= done as f64))?;
        eprintln!("skill-trainer: resuming the refinement after iteration {done} (learner: {learner}), serving skills v{version} again");
        (done, version, MetricsCsv::append(&csv, COLUMNS)?)
    } else {
        let version = broadcaster.publish(state.step, r.trainer.model(), &bytes)?;
        eprintln!(
            "skill-trainer: serving skills v{version} (step {}), refining as the learner's work orders ask ({:?} budget)",
            state.step, c.budget
        );
        (0, version, MetricsCsv::create(&csv, COLUMNS)?)
    };
    let mut watch = LearnerWatch::new(run);
    let mut pending = 0usize;
    while !shutdown::requested() {
        broadcaster.refresh()?;
        r.online.drain()?;
        r.poll_reward_model()?;
        while let Some(b) = control.try_receive()? {
            match Control::from_bytes(&b.bytes) {
                Ok(Control::Stop) => {
                    finish_steps(&mut r, &mut pending, &mut metrics, iteration, version)?;
                    r.online.drain()?;
                    r.online.commit()?;
                    r.online.write_digest(&RunDir::new(run_dir).online_digest("skill-trainer"))?;
                    return Ok(());
                }
                Ok(Control::Work(order))
                    if order.episodes.iter().any(|e| e.task_set == EpisodeSet::Train) && order.iteration > iteration =>
                {
                    // A lagging skill-trainer catches up first: every iteration gets its steps and its row.
                    catch_up(&mut r, &mut pending, &mut metrics, &mut iteration, order.iteration - 1, version)?;
                    // Every episode of the earlier iterations was published before this order: take
                    // them all into B_on now, and R̂ as trained after the last iteration, so the
                    // steps of this iteration do not depend on arrival timing.
                    r.online.drain()?;
                    r.online.commit()?;
                    r.online.note_order(&order)?;
                    iteration = order.iteration;
                    // The budget the learner's previous iteration earned (`sisl.budget`); at least one
                    // step, so every iteration has its row.
                    r.budget = (order.refine_steps as usize).max(1);
                    pending += r.budget;
                    if iteration > 1 && c.relabels() {
                        let _span = tracing::info_span!("relabel").entered();
                        if let Some(model) = r.reward_of(iteration as u64 - 1)?.cloned() {
                            let score = Score::of_config(c, config.high_level.gamma);
                            r.priorities.refresh(c.n_priority, &r.dataset, &model, score, &infer);
                        }
                    }
                }
                Ok(Control::Refresh { iteration: after }) => {
                    // Finish the steps up to that iteration first, so the refreshed skills do not depend on timing.
                    catch_up(&mut r, &mut pending, &mut metrics, &mut iteration, after, version)?;
                    let bytes = r.trainer.model_bytes();
                    version = broadcaster.publish(r.trainer.steps(), r.trainer.model(), &bytes)?;
                    let st = CheckpointState { step: state.step + r.trainer.steps(), holdout_mse: f64::NAN };
                    checkpoint::save(&run_dir.join("skills/checkpoints"), &bytes, &r.trainer.optimizer_bytes(), &st)?;
                    eprintln!("skill-trainer: published refined skills v{version} after {} refinement steps", r.trainer.steps());
                }
                // A re-sent order (an actor died) or meta-test's: only its episodes are noted.
                Ok(Control::Work(order)) => r.online.note_order(&order)?,
                Err(e) => eprintln!("warning: skill-trainer: dropped a control message: {e}"),
            }
        }
        if pending > 0 {
            let _span = tracing::info_span!("refine_step").entered();
            let step = r.step();
            pending -= 1;
            if pending == 0 {
                iteration_done(&mut metrics, &r, iteration, step, version)?;
            }
            continue;
        }
        watch.check(&control)?;
        std::thread::sleep(Duration::from_millis(1));
    }
    Ok(())
}

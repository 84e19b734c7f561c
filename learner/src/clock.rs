//! The learner's clock: the run's random stream, counters, live actors, episode orders, collection in episode-id order and the metrics log — everything an iteration needs that no algorithm owns.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use burn::tensor::Device;
use rand::RngExt;
use rand_distr::StandardNormal;
use sisl_config::Config;
use sisl_config::metrics_csv::MetricsCsv;
use sisl_config::run_dir::Pass;
use sisl_core::replay::OnlineTrajectory;
use sisl_core::rng::SislRng;
use sisl_nets::SkillModel;
use sisl_protocol::{EpisodeOrder, EpisodeSet, PolicyKind, TrajectoryDims, WorkOrder};

use crate::buffer::RowLayout;
use crate::io::Collected;
use crate::report::{RowInputs, UpdateMetrics, report_progress, row_cells};
use crate::transitions::{high_level_rows, low_level_rows, online_trajectory};
use crate::transport::Transport;

/// A collected episode.
pub struct Arrived {
    pub episode: u64,
    pub result: EpisodeResult,
    /// [`PolicyKind`] as a number.
    pub policy: u32,
    /// High-level rows `[s, z, Σr, done, s']` (π_h episodes).
    pub rows: Vec<f32>,
    /// Runs that learn from env steps (SISL, SAC, PEARL): the low-level rows `[s, a, r, done, s']`
    /// (of either policy: SISL replays π_h's posterior episodes in `B_imp`) and the trajectory
    /// `B_on` is offered.
    pub low: Option<(Vec<f32>, OnlineTrajectory)>,
    /// The observations `s_0 … s_T`, row-major, where the clock records them
    /// ([`Clock::record_observations`]); empty otherwise.
    pub observations: Vec<f32>,
}

impl Arrived {
    /// Its low-level rows `[s, a, r, done, s']`, taken out (empty where collection kept none).
    pub fn take_low_rows(&mut self) -> Vec<f32> {
        self.low.take().map(|(low, _)| low).unwrap_or_default()
    }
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

/// What a metrics row says about the iteration besides the episodes.
#[derive(Debug, Clone, Copy, Default)]
pub struct IterationLog {
    pub updates: usize,
    pub collected: Collected,
    pub update_s: f64,
    /// β of the task encoder's KL (NaN where there is no encoder).
    pub beta: f64,
}

/// The clock's state.
pub struct Clock {
    pub config: Config,
    pub dims: TrajectoryDims,
    /// Rows of the high-level buffers: `[s, z, Σr, done, s']`, or `z` = the action where the
    /// algorithm learns from env steps (PEARL; the flat test agents).
    pub layout: RowLayout,
    pub device: Device,
    /// Training tasks of the world.
    pub train_tasks: usize,
    /// The test tasks' goals in a goal-reaching world (SAC+HER's inputs); empty in the kitchen.
    pub test_goals: Vec<sisl_envs::Goal>,
    /// The acting skills (π_l decodes, p is π_h's KL prior).
    pub skills: SkillModel,
    pub skill_version: u64,
    pub rng: SislRng,
    pub io: Box<dyn Transport>,
    pub actors: usize,
    /// Ids of the actors alive at the end of the last collection; orders go to them.
    pub live: Vec<u32>,
    /// Meta-training iterations done.
    pub iteration: usize,
    pub episodes: u64,
    /// Gradient updates of the meta-trained policy (and of the flat test agents).
    pub updates: u64,
    pub run_dir: PathBuf,
    /// The run itself or a `sisl meta-test` rerun: which names its files get.
    pub pass: Pass,
    pub metrics: MetricsCsv,
    pub returns: std::fs::File,
    pub started: Instant,
    /// Whether collection also cuts each episode into low-level rows and a `B_on` trajectory.
    pub low_level: bool,
    /// Whether collection also keeps each episode's observations (the recorded evaluation passes).
    pub record_observations: bool,
}

impl Clock {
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

    /// An episode order for `task` under `policy`; actors are assigned by task so each keeps its tasks.
    pub fn order(
        &mut self,
        policy: PolicyKind,
        task_set: EpisodeSet,
        task: usize,
        latent: Vec<f32>,
        stochastic: bool,
        slot: u32,
    ) -> EpisodeOrder {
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
            policy,
            online: false,
        }
    }

    /// Sends `order` and returns its episodes — outcome and high-level rows — in episode-id order
    /// once all have arrived: not in arrival order, so that the buffers (and the whole run) do
    /// not depend on how many actors there are or how fast each is.
    pub fn collect_in_order(&mut self, order: WorkOrder) -> anyhow::Result<(Collected, Vec<Arrived>)> {
        let (layout, horizon, action, low_level) = (self.layout, self.dims.horizon, self.dims.action, self.low_level);
        let record = self.record_observations;
        let online_gamma = self.config.sisl.online_gamma;
        let mut arrived = std::collections::BTreeMap::new();
        let timeout = self.timeout();
        let collected = self.io.run_order(order, timeout, &mut |t| {
            let h = t.header();
            let mut rows = Vec::new();
            let high = h.policy == PolicyKind::High as u32;
            if high {
                high_level_rows(t, layout, horizon, action, &mut rows);
            }
            let low = low_level.then(|| {
                let mut low = Vec::new();
                low_level_rows(t, layout.state, action, &mut low);
                (low, online_trajectory(t, online_gamma))
            });
            let observations = if record { (0..=t.len()).flat_map(|k| t.state(k).iter().copied()).collect() } else { Vec::new() };
            let result = EpisodeResult { task: h.task, ret: h.ret, success: h.terminated == 1, policy: h.policy };
            arrived.insert(h.episode, Arrived { episode: h.episode, result, policy: h.policy, rows, low, observations });
        })?;
        self.refresh_live_actors();
        Ok((collected, arrived.into_values().collect()))
    }

    /// Writes the metrics row, the per-episode returns and the progress line.
    pub fn log(
        &mut self,
        phase: &str,
        iteration: usize,
        results: &[EpisodeResult],
        m: &UpdateMetrics,
        it: IterationLog,
    ) -> anyhow::Result<()> {
        use std::io::Write;
        let imp = PolicyKind::Flat as u32;
        let (imp_results, high): (Vec<EpisodeResult>, Vec<EpisodeResult>) = results.iter().partition(|r| r.policy == imp);
        // The return of π_h's episodes; in SAC runs, where only flat policies act, theirs.
        let high = if high.is_empty() { imp_results.clone() } else { high };
        let n = high.len().max(1) as f64;
        let ret = high.iter().map(|r| r.ret as f64).sum::<f64>() / n;
        let success = high.iter().filter(|r| r.success).count() as f64 / n;
        let c = it.collected;
        let steps_per_s = c.env_steps as f64 / c.seconds.max(1e-9);
        let updates_per_s = it.updates as f64 / it.update_s.max(1e-9);
        let row = RowInputs {
            iteration,
            episodes: high.len(),
            ret,
            success,
            m,
            updates: it.updates,
            env_steps: c.env_steps,
            env_steps_per_s: steps_per_s,
            updates_per_s,
            policy_lag: c.policy_lag,
            beta: it.beta,
            rejected: self.io.counts().rejected,
            wall_s: self.started.elapsed().as_secs_f64(),
            cpu_s: sisl_core::cpu::cpu_seconds(sisl_core::cpu::Who::Process),
            imp_return: mean_return(&imp_results),
            skill_version: self.skill_version,
        };
        let values: Vec<f64> = row_cells(&row).into_iter().map(|(_, v)| v).collect();
        self.metrics.labeled_row(phase, &values)?;
        for r in results {
            let policy = if r.policy == imp { "imp" } else { "high" };
            writeln!(self.returns, "{phase},{iteration},{},{},{},{policy}", r.task, r.ret, r.success as u8)?;
        }
        let of = if phase == "train" { self.config.run.iterations } else { self.config.meta_test.iterations };
        report_progress(phase, iteration, of, ret, success, steps_per_s, updates_per_s);
        Ok(())
    }
}

/// Mean return of `results`, NaN when there are none.
pub(crate) fn mean_return(results: &[EpisodeResult]) -> f64 {
    if results.is_empty() { f64::NAN } else { results.iter().map(|r| r.ret as f64).sum::<f64>() / results.len() as f64 }
}

/// Answers a requested Ctrl-C within one update.
pub(crate) fn check_interrupt() -> anyhow::Result<()> {
    if sisl_protocol::shutdown::requested() { Err(crate::io::Interrupted.into()) } else { Ok(()) }
}

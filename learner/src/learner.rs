//! The learner role's state: the clock and the run's algorithm; construction, actors, checkpoints and resume.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use burn::module::Module;
use sisl_config::Config;
use sisl_config::metrics_csv::MetricsCsv;
use sisl_config::run_dir::{Pass, RunDir};
use sisl_core::rng::seeded;
use sisl_nets::SkillModel;
use sisl_protocol::TrajectoryDims;

use crate::algos::{self, MetaTrainer, Saved};
use crate::buffer::RowLayout;
use crate::checkpoint::{self, LearnerState};
use crate::clock::Clock;
use crate::final_eval::TestOutcome;
use crate::transport::Transport;

/// The clock and the algorithm it runs.
pub struct Learner {
    pub clock: Clock,
    pub(crate) algo: Box<dyn MetaTrainer>,
}

/// Where a run's files go and what it starts with.
pub struct LearnerSetup {
    pub config: Config,
    pub dims: TrajectoryDims,
    pub train_tasks: usize,
    /// The test tasks' goals (goal-reaching worlds; empty in the kitchen).
    pub test_goals: Vec<sisl_envs::Goal>,
    pub skills: SkillModel,
    pub skill_version: u64,
    pub io: Box<dyn Transport>,
    pub actors: usize,
    pub run_dir: PathBuf,
    /// The run itself or a `sisl meta-test` rerun: which names its files get.
    pub pass: Pass,
    pub metrics: MetricsCsv,
    pub returns: std::fs::File,
}

impl Learner {
    /// A fresh learner (networks seeded by the run seed).
    pub fn new(s: LearnerSetup) -> Self {
        let device = s.config.run.device.training();
        device.seed(s.config.run.seed);
        // The buffers and the task encoder hold high-level transitions `[s, z, Σr, done, s']`, or
        // where the algorithm acts with flat actions low-level ones `[s, a, r, done, s']`.
        let z = if s.config.run.algo.uses_skills() { s.dims.z } else { s.dims.action };
        let mut clock = Clock {
            layout: RowLayout { state: s.dims.state, z },
            skills: s.skills.no_grad(),
            skill_version: s.skill_version,
            rng: seeded(s.config.run.seed, 0x1ea2),
            io: s.io,
            actors: s.actors,
            live: (0..s.actors as u32).collect(),
            iteration: 0,
            episodes: 0,
            updates: 0,
            run_dir: s.run_dir,
            pass: s.pass,
            metrics: s.metrics,
            returns: s.returns,
            started: Instant::now(),
            low_level: false,
            record_observations: false,
            train_tasks: s.train_tasks,
            test_goals: s.test_goals,
            dims: s.dims,
            device,
            config: s.config,
        };
        let algo = algos::for_run(&clock, s.train_tasks);
        clock.low_level = algo.low_level();
        Learner { clock, algo }
    }

    /// Whether the run meta-trains before the test tasks.
    pub fn meta_trains(&self) -> bool {
        self.algo.meta_trains()
    }

    /// A fresh run begins: what the algorithm starts from (SISL: `B_on` from `offline`).
    pub fn start(&mut self, offline: Option<&std::path::Path>) -> anyhow::Result<()> {
        self.algo.start(&mut self.clock, offline)
    }

    /// Waits for `actors` actors (0: as many as connect before none has joined for 3 s) and
    /// addresses orders to them.
    pub fn connect_actors(&mut self, actors: usize) -> anyhow::Result<()> {
        let c = &mut self.clock;
        if actors == 0 {
            c.actors = c.io.discover_actors(Duration::from_secs(600), Duration::from_secs(3))?;
            eprintln!("learner: {} actors connected", c.actors);
        } else {
            c.io.wait_for_actors(actors, Duration::from_secs(600))?;
        }
        c.live = (0..c.actors as u32).collect();
        c.refresh_live_actors();
        Ok(())
    }

    /// Meta-trains to `run.iterations`, first doing what a resumed run owes (SISL: a refresh it was
    /// waiting for, then a checkpoint).
    pub fn meta_train(&mut self) -> anyhow::Result<()> {
        if self.algo.finish_pending(&mut self.clock)? {
            self.checkpoint()?;
        }
        while self.algo.meta_trains() && self.clock.iteration < self.clock.config.run.iterations {
            self.train_iteration()?;
        }
        self.algo.end_training(&self.clock)
    }

    /// Writes `summary.json` (or `summary-meta-test.json`): meta-test's numbers, the counters and
    /// what the wire dropped or re-routed.
    pub fn write_summary(&self, outcome: &TestOutcome, pass: Pass) -> anyhow::Result<()> {
        let c = &self.clock;
        let counts = c.io.counts();
        let summary = serde_json::json!({
            "final_test_return": outcome.final_return,
            "final_eval_return": outcome.eval.map(|e| e.mean_return),
            "final_eval_mean_return": outcome.eval_mean.map(|e| e.mean_return),
            "final_eval_episodes": outcome.eval.map_or(0, |e| e.episodes),
            "iterations": c.iteration,
            "updates": c.updates,
            "episodes": c.episodes,
            "wall_s": c.started.elapsed().as_secs_f64(),
            "rejected_trajectories": counts.rejected,
            "reassigned_episodes": counts.reassigned,
            "duplicate_episodes": counts.duplicates,
        });
        std::fs::write(RunDir::new(&c.run_dir).summary(pass), serde_json::to_vec_pretty(&summary)?)?;
        Ok(())
    }

    /// Tells every actor (and the skill-trainer) to exit.
    pub fn stop(&mut self) -> anyhow::Result<()> {
        self.clock.io.stop()
    }

    /// Writes `checkpoints/learner/`: the algorithm's files, then the weights and `state.json`.
    pub fn checkpoint(&self) -> anyhow::Result<()> {
        let _span = tracing::info_span!("checkpoint").entered();
        let c = &self.clock;
        let dir = sisl_config::run_dir::learner_checkpoint(&c.run_dir);
        std::fs::create_dir_all(&dir)?;
        let Saved { weights, alpha, beta, imp_alpha, refresh_due, reward_steps, refine_steps } = self.algo.save(c, &dir)?;
        let state = LearnerState {
            iteration: c.iteration,
            alpha,
            beta,
            policy_version: c.io.policy_version(),
            skill_version: c.skill_version,
            episodes: c.episodes,
            updates: c.updates,
            imp_alpha,
            refresh_due,
            reward_steps,
            refine_steps,
        };
        checkpoint::save(&dir, &weights, &state)?;
        Ok(())
    }

    /// Continues meta-training from the checkpoint: its networks, coefficients and counters
    /// ([`Self::restore`]), the buffers it collected and the algorithm's own parts (SISL: π_imp,
    /// R̂, `B_imp`, `B_on`). The optimizers' moments start over.
    pub fn resume(&mut self) -> anyhow::Result<()> {
        let state = self.restore()?;
        let dir = sisl_config::run_dir::learner_checkpoint(&self.clock.run_dir);
        let with = self.algo.resume(&mut self.clock, &dir, &state)?;
        eprintln!("learner: resuming after iteration {}{with}", self.clock.iteration);
        Ok(())
    }

    /// Loads a checkpoint's networks and coefficients (for meta-test of a finished run); returns
    /// its state.
    pub fn restore(&mut self) -> anyhow::Result<LearnerState> {
        let dir = sisl_config::run_dir::learner_checkpoint(&self.clock.run_dir);
        let (w, state) = checkpoint::load(&dir)?;
        self.algo.restore(&w, &state, &dir)?;
        let c = &mut self.clock;
        c.iteration = state.iteration;
        c.episodes = state.episodes;
        c.updates = state.updates;
        Ok(state)
    }
}

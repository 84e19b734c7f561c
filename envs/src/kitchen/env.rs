//! The Kitchen env: SiMPL's `KitchenEnv` on sisl's physics — the 60-D noisy observation, the "velocity" action turned into servo targets from that observation, the ordered credit, 280 steps.

use std::path::Path;
use std::sync::Arc;

use rand::RngExt;
use sisl_core::rng::{SislRng, seeded};

use super::config::KitchenConfig;
use super::model::{KitchenModel, ROBOT_DOFS};
use super::physics::{KitchenSim, NQ};
use super::tasks::{KitchenTask, KitchenTasks, OrderedCredit};
use crate::env::clip_action;
use crate::grid::tasks::TaskFiles;
use crate::{Env, EnvError, EnvSpec, Step, TaskSet};

/// Observation: qpos[..30] (robot 9, objects 21), then the constant 30-D goal.
pub const OBS_DIM: usize = 60;

/// A loaded kitchen, shared by the envs made from it.
#[derive(Debug, Clone)]
pub struct KitchenWorld {
    pub config: KitchenConfig,
    pub model: KitchenModel,
    pub tasks: KitchenTasks,
    /// The observation's goal half.
    pub goal: [f32; NQ],
    pub spec: EnvSpec,
}

impl KitchenWorld {
    /// Validates the settings and loads the model and the task lists, relative to `base_dir`.
    pub fn load(config: &KitchenConfig, base_dir: &Path) -> Result<Arc<Self>, EnvError> {
        config.validate()?;
        let model = KitchenModel::load(&base_dir.join(&config.model))?;
        let files = TaskFiles { train: &config.train_tasks, test: &config.test_tasks, offline: &config.offline_tasks };
        let tasks = KitchenTasks::load(base_dir, &files, &model)?;
        let mut goal = [0.0f32; NQ];
        for name in &config.observation_goal {
            let k =
                model.subtask(name).ok_or_else(|| EnvError::setting("kitchen.observation_goal", format!("unknown subtask '{name}'")))?;
            let t = &model.subtasks[k];
            for (&i, g) in t.indices.iter().zip(&t.goal) {
                goal[i] = *g as f32;
            }
        }
        // Bounds: each limited joint's range and the kettle's reach, widened by the noise, a margin for
        // MuJoCo-style soft limits and the reset pose's own excess; the goal half is exact.
        let (mut low, mut high) = (vec![0.0f32; OBS_DIM], vec![0.0f32; OBS_DIM]);
        for j in &model.joints {
            let (q, amp) = (j.qpos_adr, model.obs_noise_amplitude.get(j.qpos_adr).copied().unwrap_or(0.0));
            if j.kind == "free" {
                let reach = [(-3.0, 3.0), (-3.0, 3.0), (0.0, 4.0), (-1.0, 1.0), (-1.0, 1.0), (-1.0, 1.0), (-1.0, 1.0)];
                for (k, (lo, hi)) in reach.iter().enumerate() {
                    let a = model.obs_noise_amplitude[q + k];
                    (low[q + k], high[q + k]) = ((lo - a) as f32, (hi + a) as f32);
                }
            } else {
                // The reset pose itself sits outside some ranges (the fingers at 0.048 of 0.04).
                let outside = (model.init_qpos[q] - j.range[1]).max(j.range[0] - model.init_qpos[q]).max(0.0);
                let pad = amp + 0.05 * (j.range[1] - j.range[0]) + outside;
                (low[q], high[q]) = ((j.range[0] - pad) as f32, (j.range[1] + pad) as f32);
            }
        }
        low[NQ..].copy_from_slice(&goal);
        high[NQ..].copy_from_slice(&goal);
        let spec = EnvSpec {
            obs_dim: OBS_DIM,
            act_dim: ROBOT_DOFS,
            obs_low: low,
            obs_high: high,
            act_low: vec![-1.0; ROBOT_DOFS],
            act_high: vec![1.0; ROBOT_DOFS],
            max_steps: config.max_steps,
        };
        Ok(Arc::new(KitchenWorld { config: config.clone(), model, tasks, goal, spec }))
    }

    /// Task `index` of `set`.
    pub fn task(&self, set: TaskSet, index: usize) -> Result<KitchenTask, EnvError> {
        self.tasks.task(set, index)
    }

    /// Seconds per env step (`frame_skip · timestep`, 0.08 s).
    pub fn step_duration(&self) -> f64 {
        self.model.timestep * self.model.frame_skip as f64
    }
}

/// One kitchen episode at a time.
pub struct Kitchen {
    world: Arc<KitchenWorld>,
    sim: KitchenSim,
    credit: OrderedCredit,
    rng: SislRng,
    obs: [f32; OBS_DIM],
    steps: usize,
}

impl Kitchen {
    pub fn new(world: Arc<KitchenWorld>) -> Self {
        let sim = Self::fresh_sim(&world);
        let task = world.tasks.train[0];
        let mut env = Kitchen { sim, credit: OrderedCredit::new(&task), rng: seeded(0, 0), obs: [0.0; OBS_DIM], steps: 0, world };
        env.observe();
        env
    }

    /// The physics at the reset state, stepped as the config says.
    fn fresh_sim(world: &KitchenWorld) -> KitchenSim {
        KitchenSim::new(&world.model, world.config.substeps).with_solver_iterations(world.config.solver_iterations)
    }

    /// The physics, for pictures and checks.
    pub fn sim(&self) -> &KitchenSim {
        &self.sim
    }

    /// The subtasks of the episode's task not credited yet.
    pub fn remaining(&self) -> &[usize] {
        self.credit.remaining()
    }

    /// The observation of the current state: qpos[..30] plus each entry's uniform noise, then the goal.
    fn observe(&mut self) {
        let q = self.sim.qpos();
        let noise = self.world.config.observation_noise;
        for (i, o) in self.obs[..NQ].iter_mut().enumerate() {
            let amp = self.world.model.obs_noise_amplitude[i];
            let n = if noise && amp > 0.0 { self.rng.random_range(-amp..amp) } else { 0.0 };
            *o = (q[i] + n) as f32;
        }
        self.obs[NQ..].copy_from_slice(&self.world.goal);
    }
}

impl Env for Kitchen {
    fn spec(&self) -> &EnvSpec {
        &self.world.spec
    }

    fn num_tasks(&self, set: TaskSet) -> usize {
        self.world.tasks.get(set).len()
    }

    /// The fixed reset state of D4RL (`init_qpos`, at rest): `seed` drives only the observation noise.
    fn reset(&mut self, set: TaskSet, task: usize, seed: u64) -> Result<(), EnvError> {
        let task = self.world.task(set, task)?;
        self.sim = Self::fresh_sim(&self.world);
        self.credit = OrderedCredit::new(&task);
        self.rng = seeded(seed, 0x617c);
        self.steps = 0;
        self.observe();
        Ok(())
    }

    /// `a` clipped to [−1, 1] is a desired joint velocity `action_scale · a`; the servo target is the
    /// observed joint position plus that velocity over the step, clipped to the target bounds.
    fn step(&mut self, action: &[f32]) -> Step {
        let w = &self.world;
        let dt = w.step_duration();
        // The true joint positions only where the target is not re-based on the observation.
        let q_true = (!w.config.target_from_observation).then(|| self.sim.robot_qpos());
        let target: [f64; ROBOT_DOFS] = std::array::from_fn(|i| {
            let from = q_true.map_or(self.obs[i] as f64, |q| q[i]);
            let a = action.get(i).copied().map_or(0.0, clip_action);
            let b = w.model.servo_target_bounds[i];
            (from + w.config.action_scale * a * dt).clamp(b[0], b[1])
        });
        self.sim.set_servo_targets(&target);
        if let Some(rule) = &w.config.grasp_assist {
            self.sim.update_grasp(rule);
        }
        self.sim.step();
        self.steps += 1;
        self.observe();
        let reward = self.credit.credit(&self.world.model, &self.obs) as f32;
        let terminated = self.credit.finished();
        Step { reward, terminated, truncated: !terminated && self.steps >= self.world.config.max_steps }
    }

    fn observation(&self) -> &[f32] {
        &self.obs
    }

    fn elapsed_steps(&self) -> usize {
        self.steps
    }

    fn simulator_state(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        Some((self.sim.qpos().to_vec(), self.sim.qvel().to_vec()))
    }

    fn set_from_observation(&mut self, _obs: &[f32]) -> Result<(), EnvError> {
        Err(EnvError::BadObservation("a kitchen observation holds no velocities and carries noise: it is not the simulator's state".into()))
    }
}

//! Maze2D: D4RL's point mass on SiMPL's 20×20 layout, simulated with rapier3d, and its waypoint expert.

pub mod config;
pub mod oracle;
pub mod physics;

use std::path::Path;
use std::sync::Arc;

use rand::RngExt;
use rand_distr::StandardNormal;

pub use crate::grid::{MazeLayout, MazeTask, MazeTasks, WallBlock};
pub use config::{Maze2dConfig, OracleConfig};
pub use oracle::WaypointOracle;
pub use physics::PointMass;

use crate::env::{Goal, clip_action};
use crate::expert::Expert;
use crate::grid::TaskFiles;
use crate::{Env, EnvError, EnvSpec, Step, TaskSet};
use sisl_core::rng::{SislRng, seeded};

/// Everything about the world that episodes share: settings, layout, wall boxes, task lists.
#[derive(Debug, Clone)]
pub struct Maze2dWorld {
    pub config: Maze2dConfig,
    pub layout: MazeLayout,
    pub walls: Vec<WallBlock>,
    pub tasks: MazeTasks,
    pub spec: EnvSpec,
}

impl Maze2dWorld {
    /// Validates `config`, loads its layout and task files (paths relative to `base_dir`) and checks
    /// that every task's goal can be reached from its start.
    pub fn load(config: &Maze2dConfig, base_dir: &Path) -> Result<Arc<Self>, EnvError> {
        config.validate()?;
        let layout = MazeLayout::load(&base_dir.join(&config.layout))?;
        let files = TaskFiles { train: &config.train_goals, test: &config.test_goals, offline: &config.offline_pairs };
        let tasks = MazeTasks::load(base_dir, &files, config.start, &layout, config.oracle.discount)?;
        let walls = layout.wall_blocks();
        let off = config.coordinate_offset as f32;
        let (mass, dt) = (config.mass(), config.dt);
        let vmax = ((mass * config.velocity_clip + dt * config.gear) / (mass + dt * config.joint_damping)) as f32;
        let spec = EnvSpec {
            obs_dim: 4,
            act_dim: 2,
            obs_low: vec![0.5 - off, 0.5 - off, -vmax, -vmax],
            obs_high: vec![layout.rows() as f32 - 1.5 - off, layout.cols() as f32 - 1.5 - off, vmax, vmax],
            act_low: vec![-1.0; 2],
            act_high: vec![1.0; 2],
            max_steps: config.max_steps,
        };
        Ok(Arc::new(Maze2dWorld { config: config.clone(), layout, walls, tasks, spec }))
    }

    /// Task `index` of `set`.
    pub fn task(&self, set: TaskSet, index: usize) -> Result<MazeTask, EnvError> {
        self.tasks.task(set, index)
    }

    /// Task `index`'s goal: its goal cell's centre in the observation's (x, y), the success radius.
    pub fn goal(&self, set: TaskSet, index: usize) -> Result<Goal, EnvError> {
        let g = self.task(set, index)?.goal;
        Ok(Goal { position: [g[0] as f64, g[1] as f64], radius: self.config.success_radius })
    }
}

/// One Maze2D environment instance.
pub struct Maze2d {
    world: Arc<Maze2dWorld>,
    sim: PointMass,
    goal: Goal,
    obs: [f32; 4],
    steps: usize,
}

impl Maze2d {
    /// An environment of `world`, placed at the first training task until the first `reset`.
    pub fn new(world: Arc<Maze2dWorld>) -> Self {
        let start = world.config.start.map(|c| c as f64);
        let sim = PointMass::new(&world.config, &world.walls, start, [0.0, 0.0]);
        let goal = Goal { position: start, radius: world.config.success_radius };
        let mut env = Maze2d { world, sim, goal, obs: [0.0; 4], steps: 0 };
        env.observe();
        env
    }

    /// The shared world.
    pub fn world(&self) -> &Arc<Maze2dWorld> {
        &self.world
    }

    /// Exact (f64) position of the ball.
    pub fn position(&self) -> [f64; 2] {
        self.sim.position()
    }

    /// Exact (f64) velocity of the ball.
    pub fn velocity(&self) -> [f64; 2] {
        self.sim.velocity()
    }

    /// Places the ball at an exact state, e.g. to test the physics from a chosen start.
    pub fn set_state(&mut self, pos: [f64; 2], vel: [f64; 2]) {
        self.sim = PointMass::new(&self.world.config, &self.world.walls, pos, vel);
        self.observe();
    }

    fn observe(&mut self) {
        let (p, v) = (self.sim.position(), self.sim.velocity());
        self.obs = [p[0] as f32, p[1] as f32, v[0] as f32, v[1] as f32];
    }
}

impl Env for Maze2d {
    fn spec(&self) -> &EnvSpec {
        &self.world.spec
    }

    fn num_tasks(&self, set: TaskSet) -> usize {
        self.world.tasks.get(set).len()
    }

    fn reset(&mut self, set: TaskSet, task: usize, seed: u64) -> Result<(), EnvError> {
        let t = self.world.task(set, task)?;
        let cfg = &self.world.config;
        let mut rng = seeded(seed, 0);
        let noise = cfg.start_noise;
        let jitter = |rng: &mut SislRng| if noise > 0.0 { rng.random_range(-noise..noise) } else { 0.0 };
        let pos = [t.start[0] as f64 + jitter(&mut rng), t.start[1] as f64 + jitter(&mut rng)];
        let vx: f64 = rng.sample(StandardNormal);
        let vy: f64 = rng.sample(StandardNormal);
        self.goal = self.world.goal(set, task)?;
        self.steps = 0;
        self.set_state(pos, [cfg.start_velocity_std * vx, cfg.start_velocity_std * vy]);
        Ok(())
    }

    fn step(&mut self, action: &[f32]) -> Step {
        let a = [clip_action(action[0]), clip_action(action[1])];
        self.sim.step(&self.world.config, a);
        self.steps += 1;
        self.observe();
        let c = &self.world.config;
        Step::reaching(self.sim.position(), self.goal, self.steps, c.max_steps)
    }

    fn observation(&self) -> &[f32] {
        &self.obs
    }

    fn elapsed_steps(&self) -> usize {
        self.steps
    }

    fn set_from_observation(&mut self, obs: &[f32]) -> Result<(), EnvError> {
        crate::error::check_observation(obs, 4)?;
        self.set_state([obs[0] as f64, obs[1] as f64], [obs[2] as f64, obs[3] as f64]);
        Ok(())
    }
}

/// The Maze2D expert: a [`WaypointOracle`] planned toward the task's goal at every episode start.
pub struct Maze2dExpert {
    world: Arc<Maze2dWorld>,
    oracle: Option<WaypointOracle>,
}

impl Maze2dExpert {
    pub fn new(world: Arc<Maze2dWorld>) -> Self {
        Maze2dExpert { world, oracle: None }
    }
}

impl Expert for Maze2dExpert {
    fn begin(&mut self, set: TaskSet, task: usize, obs: &[f32], rng: &mut SislRng) -> Result<(), EnvError> {
        let goal = self.world.task(set, task)?.goal;
        let pos = [obs[0] as f64, obs[1] as f64];
        self.oracle = Some(WaypointOracle::plan(&self.world.config.oracle, &self.world.layout, pos, goal, rng)?);
        Ok(())
    }

    fn act(&mut self, obs: &[f32], out: &mut [f32]) {
        let oracle = self.oracle.as_mut().expect("Expert::begin must be called after each reset");
        let a = oracle.act([obs[0] as f64, obs[1] as f64], [obs[2] as f64, obs[3] as f64]);
        out[0] = a[0] as f32;
        out[1] = a[1] as f32;
    }
}

#[cfg(test)]
mod tests;

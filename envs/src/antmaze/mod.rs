//! AntMaze: the D4RL ant (MuJoCo's compiled model, on rapier3d) on the authors' 10×10 maze, and its gait oracle.

pub mod config;
pub mod gait;
pub mod maze;
pub mod model;
pub mod physics;

use std::path::Path;
use std::sync::Arc;

use rand::RngExt;
use rand_distr::StandardNormal;

pub use config::{AntMazeConfig, GaitConfig, PhysicsConfig};
pub use gait::{GaitOracle, Leg};
pub use maze::MazeFrame;
pub use model::{AntModel, NQ, NU, NV};
pub use physics::{AntSim, WallBox};

use crate::env::{Goal, clip_action};
use crate::expert::Expert;
use crate::grid::{MazeLayout, MazeTask, MazeTasks, TaskFiles};
use crate::{Env, EnvError, EnvSpec, Step, TaskSet};
use sisl_core::rng::{SislRng, seeded};

/// Length of an observation: MuJoCo's `qpos[:15]` and `qvel[:14]`.
pub const OBS_DIM: usize = NQ + NV;

/// Everything episodes share: settings, the compiled model, the maze, task lists, legs.
#[derive(Debug, Clone)]
pub struct AntMazeWorld {
    pub config: AntMazeConfig,
    pub model: AntModel,
    pub layout: MazeLayout,
    pub frame: MazeFrame,
    pub walls: Vec<WallBox>,
    pub tasks: MazeTasks,
    pub spec: EnvSpec,
    /// The four legs, in qpos order (leg k: hip qpos 7 + 2k, ankle 8 + 2k).
    pub legs: [Leg; 4],
    /// Actuator m drives qpos index `drives[m]`.
    pub drives: [usize; NU],
    /// Env step, s (MuJoCo's timestep × frame_skip).
    pub dt: f64,
}

impl AntMazeWorld {
    /// Validates `config`, loads the model, layout and task files (paths relative to `base_dir`)
    /// and checks that every goal can be reached from its start.
    pub fn load(config: &AntMazeConfig, base_dir: &Path) -> Result<Arc<Self>, EnvError> {
        config.validate()?;
        let model_path = base_dir.join(&config.model);
        let model = AntModel::load(&model_path)?;
        let layout = MazeLayout::load(&base_dir.join(&config.layout))?;
        if !layout.is_free(config.start[0], config.start[1]) {
            return Err(EnvError::setting(
                "antmaze.start",
                format!("cell ({}, {}) is not a free cell of the layout", config.start[0], config.start[1]),
            ));
        }
        let files = TaskFiles { train: &config.train_goals, test: &config.test_goals, offline: &config.offline_pairs };
        let tasks = MazeTasks::load(base_dir, &files, config.start, &layout, config.oracle.discount)?;
        let frame = MazeFrame { cell_size: config.cell_size, origin_cell: config.origin_cell };
        let walls = frame.walls(&layout, config.wall_height);
        let legs = legs(&model).map_err(|why| EnvError::malformed(&model_path, why))?;
        let mut drives = [0; NU];
        for (d, a) in drives.iter_mut().zip(&model.actuators) {
            *d = model.joints[a.joint].qpos_adr;
        }
        let (lo, hi) = (frame.centre([0, 0]), frame.centre([layout.rows() as i64 - 1, layout.cols() as i64 - 1]));
        let mut obs_low = vec![f32::NEG_INFINITY; OBS_DIM];
        let mut obs_high = vec![f32::INFINITY; OBS_DIM];
        (obs_low[0], obs_low[1], obs_high[0], obs_high[1]) = (lo[0] as f32, lo[1] as f32, hi[0] as f32, hi[1] as f32);
        for k in 3..7 {
            (obs_low[k], obs_high[k]) = (-1.0, 1.0);
        }
        let spec = EnvSpec {
            obs_dim: OBS_DIM,
            act_dim: NU,
            obs_low,
            obs_high,
            act_low: vec![-1.0; NU],
            act_high: vec![1.0; NU],
            max_steps: config.max_steps,
        };
        let dt = model.timestep * model.frame_skip as f64;
        Ok(Arc::new(AntMazeWorld { config: config.clone(), model, layout, frame, walls, tasks, spec, legs, drives, dt }))
    }

    /// Task `index` of `set`.
    pub fn task(&self, set: TaskSet, index: usize) -> Result<MazeTask, EnvError> {
        self.tasks.task(set, index)
    }

    /// Task `index`'s goal: its goal cell's centre in world (x, y) (the torso's, the observation's
    /// first two entries), the success radius.
    pub fn goal(&self, set: TaskSet, index: usize) -> Result<Goal, EnvError> {
        Ok(Goal { position: self.frame.centre(self.task(set, index)?.goal), radius: self.config.success_radius })
    }

    /// The reset state of a task: qpos0 at the start cell's centre plus U(−n, n) on every qpos
    /// entry, N(0, σ²) on every qvel entry (D4RL's `reset_model`); the quaternion is normalised.
    pub fn reset_state(&self, start: [i64; 2], seed: u64) -> ([f64; NQ], [f64; NV]) {
        let mut rng = seeded(seed, 0);
        let mut qpos = [0.0; NQ];
        qpos.copy_from_slice(&self.model.qpos0);
        let centre = self.frame.centre(start);
        (qpos[0], qpos[1]) = (centre[0], centre[1]);
        let n = self.config.reset_qpos_noise;
        for q in qpos.iter_mut() {
            if n > 0.0 {
                *q += rng.random_range(-n..n);
            }
        }
        let norm = qpos[3..7].iter().map(|v| v * v).sum::<f64>().sqrt();
        for q in &mut qpos[3..7] {
            *q /= norm;
        }
        let mut qvel = [0.0; NV];
        for v in qvel.iter_mut() {
            let z: f64 = rng.sample(StandardNormal);
            *v = self.config.reset_qvel_std * z;
        }
        (qpos, qvel)
    }
}

/// The legs from the model: hinge 2k a hip about the torso's z, hinge 2k + 1 its ankle on the
/// body below it; the leg's planar angle from the hip's position, the ankle's sign from its range.
fn legs(model: &AntModel) -> Result<[Leg; 4], String> {
    let mut legs = [Leg { hip: 0, ankle: 0, angle: 0.0, ankle_sign: 1.0 }; 4];
    for (k, leg) in legs.iter_mut().enumerate() {
        let (hip, ankle) = (&model.joints[1 + 2 * k], &model.joints[2 + 2 * k]);
        if hip.axis[2].abs() < 0.99 || model.bodies[ankle.body as usize].parent != hip.body {
            return Err(format!("joints '{}' and '{}' are not a hip about z and the ankle below it", hip.name, ankle.name));
        }
        let mut at = [0.0; 2];
        let mut b = hip.body;
        while b > 0 {
            at[0] += model.bodies[b as usize].pos[0];
            at[1] += model.bodies[b as usize].pos[1];
            b = model.bodies[b as usize].parent;
        }
        let sign = if ankle.range[0] > 0.0 { 1.0 } else { -1.0 };
        *leg = Leg { hip: hip.qpos_adr, ankle: ankle.qpos_adr, angle: at[1].atan2(at[0]), ankle_sign: sign };
    }
    Ok(legs)
}

/// One AntMaze environment instance.
pub struct AntMaze {
    world: Arc<AntMazeWorld>,
    sim: AntSim,
    goal: Goal,
    obs: [f32; OBS_DIM],
    steps: usize,
}

impl AntMaze {
    /// An environment of `world`, placed at the start cell until the first `reset`.
    pub fn new(world: Arc<AntMazeWorld>) -> Self {
        let (qpos, qvel) = world.reset_state(world.config.start, 0);
        let sim = AntSim::new(&world.model, &world.config.physics, &world.walls, &qpos, &qvel);
        let goal = Goal { position: world.frame.centre(world.config.start), radius: world.config.success_radius };
        let mut env = AntMaze { world, sim, goal, obs: [0.0; OBS_DIM], steps: 0 };
        env.observe();
        env
    }

    /// The shared world.
    pub fn world(&self) -> &Arc<AntMazeWorld> {
        &self.world
    }

    /// Places the ant at an exact generalised state, e.g. to compare one step with MuJoCo's.
    pub fn set_state(&mut self, qpos: &[f64; NQ], qvel: &[f64; NV]) {
        self.sim = AntSim::new(&self.world.model, &self.world.config.physics, &self.world.walls, qpos, qvel);
        self.observe();
    }

    /// Exact (f64) generalised coordinates and velocities.
    pub fn state(&self) -> ([f64; NQ], [f64; NV]) {
        (self.sim.qpos(), self.sim.qvel())
    }

    /// The simulation, for pictures of the bodies.
    pub fn sim(&self) -> &AntSim {
        &self.sim
    }

    fn observe(&mut self) {
        let (q, v) = (self.sim.qpos(), self.sim.qvel());
        for (o, x) in self.obs.iter_mut().zip(q.iter().chain(v.iter())) {
            *o = *x as f32;
        }
    }
}

impl Env for AntMaze {
    fn spec(&self) -> &EnvSpec {
        &self.world.spec
    }

    fn num_tasks(&self, set: TaskSet) -> usize {
        self.world.tasks.get(set).len()
    }

    fn reset(&mut self, set: TaskSet, task: usize, seed: u64) -> Result<(), EnvError> {
        let t = self.world.task(set, task)?;
        let (qpos, qvel) = self.world.reset_state(t.start, seed);
        self.goal = self.world.goal(set, task)?;
        self.steps = 0;
        self.set_state(&qpos, &qvel);
        Ok(())
    }

    fn step(&mut self, action: &[f32]) -> Step {
        let mut ctrl = [0.0; NU];
        for ((c, a), act) in ctrl.iter_mut().zip(action).zip(&self.world.model.actuators) {
            // NormalizedBoxEnv's affine map of [-1, 1] onto the control range.
            let [lo, hi] = act.ctrlrange;
            *c = lo + (clip_action(*a) + 1.0) * 0.5 * (hi - lo);
        }
        self.sim.set_controls(&ctrl);
        self.sim.step();
        self.steps += 1;
        self.observe();
        let (q, c) = (self.sim.qpos(), &self.world.config);
        Step::reaching([q[0], q[1]], self.goal, self.steps, c.max_steps)
    }

    fn observation(&self) -> &[f32] {
        &self.obs
    }

    fn elapsed_steps(&self) -> usize {
        self.steps
    }

    fn set_from_observation(&mut self, obs: &[f32]) -> Result<(), EnvError> {
        crate::error::check_observation(obs, OBS_DIM)?;
        let (mut qpos, mut qvel) = ([0.0; NQ], [0.0; NV]);
        for (q, o) in qpos.iter_mut().chain(qvel.iter_mut()).zip(obs) {
            *q = *o as f64;
        }
        let norm = qpos[3..7].iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm < 1e-6 {
            return Err(EnvError::BadObservation("the torso quaternion (entries 3..7) is zero".into()));
        }
        for q in &mut qpos[3..7] {
            *q /= norm;
        }
        self.set_state(&qpos, &qvel);
        Ok(())
    }
}

/// The AntMaze expert: a [`GaitOracle`] toward the task's goal, re-planned at every episode start.
pub struct AntMazeExpert {
    world: Arc<AntMazeWorld>,
    oracle: Option<GaitOracle>,
}

impl AntMazeExpert {
    pub fn new(world: Arc<AntMazeWorld>) -> Self {
        AntMazeExpert { world, oracle: None }
    }
}

impl Expert for AntMazeExpert {
    fn begin(&mut self, set: TaskSet, task: usize, _obs: &[f32], rng: &mut SislRng) -> Result<(), EnvError> {
        let w = &self.world;
        let goal = w.task(set, task)?.goal;
        let seed: u64 = rng.random();
        self.oracle = Some(GaitOracle::new(&w.config.oracle, w.frame, w.legs, w.drives, &w.layout, goal, w.dt, seed));
        Ok(())
    }

    fn act(&mut self, obs: &[f32], out: &mut [f32]) {
        let oracle = self.oracle.as_mut().expect("Expert::begin must be called after each reset");
        oracle.act(obs, out);
    }
}

#[cfg(test)]
mod tests;

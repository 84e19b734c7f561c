//! The `Env` trait every world implements, with what the worlds share: task sets and lists, the spec, a step's outcome, the action clip.

use crate::EnvError;

/// The three task lists a world carries: meta-training goals, unseen meta-test goals, and the
/// (start, goal) pairs the offline data is collected on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TaskSet {
    Train,
    Test,
    Offline,
}

impl TaskSet {
    /// The name used in messages and files.
    pub fn name(self) -> &'static str {
        match self {
            TaskSet::Train => "train",
            TaskSet::Test => "test",
            TaskSet::Offline => "offline",
        }
    }
}

/// A world's three task lists (its own task type: a maze's start and goal, a kitchen's subtasks).
#[derive(Debug, Clone, PartialEq)]
pub struct TaskLists<T> {
    pub train: Vec<T>,
    pub test: Vec<T>,
    pub offline: Vec<T>,
}

impl<T> TaskLists<T> {
    /// Reads the three lists `files` names (relative to `base_dir`), each with `parse(text, path)`.
    pub fn read(
        base_dir: &std::path::Path,
        files: &crate::grid::tasks::TaskFiles,
        parse: impl Fn(&str, &std::path::Path) -> Result<Vec<T>, EnvError>,
    ) -> Result<Self, EnvError> {
        let read = |name: &str| -> Result<Vec<T>, EnvError> {
            let path = base_dir.join(name);
            let text = std::fs::read_to_string(&path).map_err(|source| EnvError::Read { path: path.clone(), source })?;
            parse(&text, &path)
        };
        Ok(TaskLists { train: read(files.train)?, test: read(files.test)?, offline: read(files.offline)? })
    }
}

impl<T: Copy> TaskLists<T> {
    /// The list of a task set.
    pub fn get(&self, set: TaskSet) -> &[T] {
        match set {
            TaskSet::Train => &self.train,
            TaskSet::Test => &self.test,
            TaskSet::Offline => &self.offline,
        }
    }

    /// Task `index` of `set`.
    pub fn task(&self, set: TaskSet, index: usize) -> Result<T, EnvError> {
        let list = self.get(set);
        list.get(index).copied().ok_or(EnvError::TaskOutOfRange { set: set.name(), index, len: list.len() })
    }
}

/// Shapes and bounds of a world's observations and actions.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvSpec {
    /// Length of an observation vector.
    pub obs_dim: usize,
    /// Length of an action vector.
    pub act_dim: usize,
    /// Per-dimension lower bound of the observation (a bound the world guarantees, not a clip).
    pub obs_low: Vec<f32>,
    /// Per-dimension upper bound of the observation.
    pub obs_high: Vec<f32>,
    /// Per-dimension lower bound of the action; actions outside are clipped by `step`.
    pub act_low: Vec<f32>,
    /// Per-dimension upper bound of the action.
    pub act_high: Vec<f32>,
    /// Episode length limit: `step` reports `truncated` when it is reached.
    pub max_steps: usize,
}

/// What one `step` produced; the new observation is read with [`Env::observation`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    pub reward: f32,
    /// The task is solved and the episode ends here (a true terminal for bootstrapping).
    pub terminated: bool,
    /// The time limit was reached without `terminated` (bootstrapping should continue).
    pub truncated: bool,
}

impl Step {
    /// Whether the episode is over for either reason.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }

    /// A goal-reaching world's step (Maze2D, AntMaze): reward 1 and termination within `radius` of
    /// the goal in (x, y), truncation once `steps` reaches `max_steps`.
    pub fn reaching(pos: [f64; 2], goal: Goal, steps: usize, max_steps: usize) -> Step {
        let reached = goal.reached(pos);
        Step { reward: if reached { 1.0 } else { 0.0 }, terminated: reached, truncated: !reached && steps >= max_steps }
    }
}

/// A goal-reaching task's goal as its env checks it: a position (x, y), reached within `radius`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goal {
    pub position: [f64; 2],
    pub radius: f64,
}

impl Goal {
    /// The position (x, y) an observation of a goal-reaching world is at: its first two entries.
    pub fn achieved(obs: &[f32]) -> [f64; 2] {
        [obs[0] as f64, obs[1] as f64]
    }

    /// Whether `at` is within the radius.
    pub fn reached(&self, at: [f64; 2]) -> bool {
        ((at[0] - self.position[0]).powi(2) + (at[1] - self.position[1]).powi(2)).sqrt() <= self.radius
    }
}

/// An action entry as the worlds apply it: clipped to [−1, 1], a non-finite value as 0.
pub fn clip_action(a: f32) -> f64 {
    if a.is_finite() { a.clamp(-1.0, 1.0) as f64 } else { 0.0 }
}

/// A world with task sets, stepped one action at a time.
///
/// Call protocol: `reset(set, task, seed)` once per episode, then `step(action)` until
/// `Step::done()`; read the observation after either with `observation()`. The same
/// `(set, task, seed)` and the same actions give the same episode, bit for bit, whatever ran before.
/// Stepping past the end keeps simulating (the flags stay set); it is not an error.
pub trait Env {
    /// Dimensions and bounds.
    fn spec(&self) -> &EnvSpec;
    /// Number of tasks in a task set.
    fn num_tasks(&self, set: TaskSet) -> usize;
    /// Starts an episode of task `task` of `set`; `seed` drives the start-state noise.
    fn reset(&mut self, set: TaskSet, task: usize, seed: u64) -> Result<(), EnvError>;
    /// Applies one action (clipped to the action bounds) and advances one env step.
    fn step(&mut self, action: &[f32]) -> Step;
    /// The current observation, `spec().obs_dim` long.
    fn observation(&self) -> &[f32];
    /// Steps taken since the last reset.
    fn elapsed_steps(&self) -> usize;
    /// Places the world at the state `obs` describes, for replaying data from a recorded state
    /// (pictures, fidelity checks); the step count and the task stay. Worlds whose observation is
    /// not their whole state say so in the error.
    fn set_from_observation(&mut self, obs: &[f32]) -> Result<(), EnvError>;
    /// The simulator's true state (`qpos`, `qvel` in MuJoCo's layout) where the observation is not
    /// it: stored beside a dataset's observations and given to the world's expert.
    fn simulator_state(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        None
    }
}

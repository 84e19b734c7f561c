//! The `[kitchen]` settings: the exported model and task files, physics substeps and solver iterations, the episode limit, and the original env's observation noise and "velocity" action, each a switch.

use serde::{Deserialize, Serialize};

use super::physics::{GraspRule, SOLVER_ITERATIONS};
use crate::EnvError;
use crate::error::positive;

/// Kitchen world settings. Defaults are SiMPL's `KitchenEnv` over D4RL's `KitchenV0` (WORLDS.md §2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct KitchenConfig {
    /// The compiled kitchen (`scripts/export_kitchen_model.py`), relative to the config file.
    pub model: String,
    /// Task lists, CSV `subtask1,…,subtask4` of subtask names in order.
    pub train_tasks: String,
    pub test_tasks: String,
    pub offline_tasks: String,
    /// Time limit in env steps (SISL's `episode_max_step`).
    pub max_steps: usize,
    /// rapier steps per env step of `frame_skip · timestep` (MuJoCo: 40 of 2 ms).
    pub substeps: usize,
    /// rapier's solver iterations per rapier step (`physics::SOLVER_ITERATIONS`, one: MuJoCo's 2 ms step,
    /// 3× faster than rapier's default 4 with the same one-step error and oracle; docs/kitchen.md).
    pub solver_iterations: usize,
    /// Uniform observation noise of each entry's exported amplitude (D4RL's `robot_noise_ratio` 0.1).
    pub observation_noise: bool,
    /// The servo target is `observed q + action_scale · a · step duration` from the noisy observation, as
    /// D4RL's `Robot_VelAct` does; off, from the true joint positions.
    pub target_from_observation: bool,
    /// Desired joint velocity per unit action (D4RL's `act_amp`), rad/s (m/s for the fingers).
    pub action_scale: f64,
    /// The subtasks whose completed values fill the observation's constant goal half (SiMPL's
    /// `_get_task_goal(task=None)`: the same for every task).
    pub observation_goal: Vec<String>,
    /// The grasp assist (`physics/grasp.rs`): a joint holds the microwave's, a hinge door's or the
    /// kettle's handle to the hand while both finger targets are below `close_below` with the
    /// fingertips within `radius` of it, until both are above `open_above`. Not in the original (its
    /// fingers hold by friction); absent, off.
    pub grasp_assist: Option<GraspRule>,
}

impl Default for KitchenConfig {
    fn default() -> Self {
        KitchenConfig {
            model: "kitchen/kitchen-model.json".into(),
            train_tasks: "kitchen/train-tasks.csv".into(),
            test_tasks: "kitchen/test-tasks.csv".into(),
            offline_tasks: "kitchen/offline-tasks.csv".into(),
            max_steps: 280,
            substeps: 40,
            solver_iterations: SOLVER_ITERATIONS,
            observation_noise: true,
            target_from_observation: true,
            action_scale: 2.0,
            observation_goal: ["microwave", "kettle", "bottom burner", "light switch"].map(String::from).to_vec(),
            grasp_assist: Some(GraspRule { close_below: 0.015, open_above: 0.025, radius: 0.045 }),
        }
    }
}

impl KitchenConfig {
    pub fn validate(&self) -> Result<(), EnvError> {
        if self.max_steps == 0 {
            return Err(EnvError::setting("kitchen.max_steps", "must be at least 1"));
        }
        if self.substeps == 0 {
            return Err(EnvError::setting("kitchen.substeps", "must be at least 1"));
        }
        if self.solver_iterations == 0 {
            return Err(EnvError::setting("kitchen.solver_iterations", "must be at least 1"));
        }
        if let Some(g) = &self.grasp_assist {
            positive("kitchen.grasp_assist.radius", g.radius)?;
            if !(g.close_below.is_finite() && g.open_above.is_finite() && g.close_below < g.open_above) {
                return Err(EnvError::setting("kitchen.grasp_assist", "close_below must be below open_above"));
            }
        }
        positive("kitchen.action_scale", self.action_scale)
    }
}

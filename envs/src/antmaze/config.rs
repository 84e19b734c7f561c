//! The `[antmaze]` config section: the ant model file, the maze and its task files, physics substeps and contact settings, reset noise, and the gait oracle's gains.

use serde::{Deserialize, Serialize};

use crate::EnvError;
use crate::error::{non_negative, positive};

/// AntMaze world settings. Defaults are the D4RL ant on the authors' 10×10 maze (SPEC §3, WORLDS.md §3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AntMazeConfig {
    /// The compiled ant (`scripts/export_ant_model.py`), relative to the config file.
    pub model: String,
    /// Layout file (`#` wall, `O` free; string row = y, column = x), relative to the config file.
    pub layout: String,
    /// Meta-training goals, CSV `row,col`.
    pub train_goals: String,
    /// Meta-test goals, CSV `row,col`.
    pub test_goals: String,
    /// Offline (start, goal) pairs, CSV `start_row,start_col,goal_row,goal_col`.
    pub offline_pairs: String,
    /// Start cell of the train and test tasks.
    pub start: [i64; 2],
    /// The cell whose centre is the world origin (D4RL puts the torso's qpos origin at cell (1, 1)).
    pub origin_cell: [i64; 2],
    /// Side of a maze cell, m (D4RL `maze_size_scaling`).
    pub cell_size: f64,
    /// Height of the walls, m (D4RL `maze_height · maze_size_scaling`).
    pub wall_height: f64,
    /// Reset noise: U(−n, n) on every qpos entry (the quaternion is normalised after).
    pub reset_qpos_noise: f64,
    /// Reset noise: std · N(0, 1) on every qvel entry.
    pub reset_qvel_std: f64,
    /// The goal is reached when the torso's (x, y) is at most this far from the goal cell's centre.
    pub success_radius: f64,
    /// Time limit in env steps.
    pub max_steps: usize,
    /// rapier settings.
    pub physics: PhysicsConfig,
    /// The gait oracle that produces the offline data.
    pub oracle: GaitConfig,
}

impl Default for AntMazeConfig {
    fn default() -> Self {
        AntMazeConfig {
            model: "antmaze/ant-model.json".into(),
            layout: "antmaze/layout-10x10.txt".into(),
            train_goals: "antmaze/train-goals.csv".into(),
            test_goals: "antmaze/test-goals.csv".into(),
            offline_pairs: "antmaze/offline-pairs.csv".into(),
            start: [5, 5],
            origin_cell: [1, 1],
            cell_size: 4.0,
            wall_height: 2.0,
            reset_qpos_noise: 0.1,
            reset_qvel_std: 0.1,
            success_radius: 0.5,
            max_steps: 1000,
            physics: PhysicsConfig::default(),
            oracle: GaitConfig::default(),
        }
    }
}

/// How rapier integrates the ant; chosen by measurement against MuJoCo (docs/antmaze.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PhysicsConfig {
    /// rapier steps per env step (MuJoCo: 5 RK4 steps of 0.02 s). Each recomputes the contacts
    /// and the limits' springs; the one-step error against MuJoCo halves from 5 to 10 (docs/antmaze.md).
    pub substeps: usize,
    /// Solver iterations inside each of them (rapier's small steps with the mass matrix held: cheap,
    /// and no substitute for more steps, docs/antmaze.md).
    pub solver_iterations: usize,
    /// Contact softness: natural frequency, Hz, and damping ratio.
    pub contact_frequency: f64,
    pub contact_damping_ratio: f64,
    /// rapier's contact skin = MuJoCo's geom margin times this.
    pub margin_scale: f64,
    /// One Coulomb friction constraint per contact point instead of rapier's simplified model.
    pub coulomb_friction: bool,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        PhysicsConfig {
            substeps: 10,
            solver_iterations: 1,
            contact_frequency: 10.0,
            contact_damping_ratio: 1.0,
            margin_scale: 1.0,
            coulomb_friction: true,
        }
    }
}

/// A diagonal trot steered in the torso frame toward the next BFS waypoint (WORLDS.md §3.5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GaitConfig {
    /// Stride frequency, Hz.
    pub frequency: f64,
    /// Hip swing amplitude, degrees.
    pub hip_amplitude: f64,
    /// Ankle angle in stance and at the top of the lift, degrees (magnitudes; each leg's sign from its range).
    pub ankle_stance: f64,
    pub ankle_lift: f64,
    /// +1 or −1: which half of the hip swing is the power stroke.
    pub direction: f64,
    /// Joint PD gains on the action scale (a = clip(kp·(q* − q) − kd·q̇, ±1)).
    pub kp: f64,
    pub kd: f64,
    /// The amplitude ramps in linearly over this many seconds after a reset.
    pub ramp: f64,
    /// Intermediate waypoints are their cell's centre plus U(−j, j) m per axis, drawn when the next cell changes.
    pub waypoint_jitter: f64,
    /// Grid Q-iteration discount for the cell plan.
    pub discount: f64,
}

impl Default for GaitConfig {
    fn default() -> Self {
        GaitConfig {
            frequency: 1.0,
            hip_amplitude: 30.0,
            ankle_stance: 30.0,
            ankle_lift: 60.0,
            direction: -1.0,
            kp: 3.0,
            kd: 0.1,
            ramp: 1.0,
            waypoint_jitter: 0.5,
            discount: 0.99,
        }
    }
}

impl AntMazeConfig {
    /// Checks every numeric setting; file contents are checked when they are loaded.
    pub fn validate(&self) -> Result<(), EnvError> {
        positive("antmaze.cell_size", self.cell_size)?;
        positive("antmaze.wall_height", self.wall_height)?;
        non_negative("antmaze.reset_qpos_noise", self.reset_qpos_noise)?;
        non_negative("antmaze.reset_qvel_std", self.reset_qvel_std)?;
        positive("antmaze.success_radius", self.success_radius)?;
        if self.max_steps == 0 {
            return Err(EnvError::setting("antmaze.max_steps", "must be at least 1"));
        }
        let p = &self.physics;
        if p.substeps == 0 {
            return Err(EnvError::setting("antmaze.physics.substeps", "must be at least 1"));
        }
        if p.solver_iterations == 0 {
            return Err(EnvError::setting("antmaze.physics.solver_iterations", "must be at least 1"));
        }
        positive("antmaze.physics.contact_frequency", p.contact_frequency)?;
        non_negative("antmaze.physics.contact_damping_ratio", p.contact_damping_ratio)?;
        non_negative("antmaze.physics.margin_scale", p.margin_scale)?;
        let o = &self.oracle;
        positive("antmaze.oracle.frequency", o.frequency)?;
        non_negative("antmaze.oracle.hip_amplitude", o.hip_amplitude)?;
        non_negative("antmaze.oracle.ankle_stance", o.ankle_stance)?;
        non_negative("antmaze.oracle.ankle_lift", o.ankle_lift)?;
        if o.direction != 1.0 && o.direction != -1.0 {
            return Err(EnvError::setting("antmaze.oracle.direction", format!("must be 1 or -1, got {}", o.direction)));
        }
        positive("antmaze.oracle.kp", o.kp)?;
        non_negative("antmaze.oracle.kd", o.kd)?;
        non_negative("antmaze.oracle.ramp", o.ramp)?;
        if !(o.waypoint_jitter >= 0.0 && o.waypoint_jitter < self.cell_size / 2.0) {
            return Err(EnvError::setting(
                "antmaze.oracle.waypoint_jitter",
                "must be in [0, cell_size / 2) (a waypoint stays in its cell)",
            ));
        }
        if !(o.discount > 0.0 && o.discount < 1.0) {
            return Err(EnvError::setting("antmaze.oracle.discount", format!("must be in (0, 1), got {}", o.discount)));
        }
        Ok(())
    }
}

//! The `[maze2d]` and `[maze2d.oracle]` config sections: D4RL point-mass physics, task files and waypoint-oracle gains.

use serde::{Deserialize, Serialize};

use crate::EnvError;
use crate::error::{non_negative, positive};

/// Maze2D world settings. Defaults are D4RL's point mass with SiMPL's task rules (SPEC §3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Maze2dConfig {
    /// Layout file (`#` wall, `O`/`G` free; string row = x, column = y), relative to the config file.
    pub layout: String,
    /// Meta-training goals, CSV `row,col`.
    pub train_goals: String,
    /// Meta-test goals, CSV `row,col`.
    pub test_goals: String,
    /// Offline (start, goal) pairs, CSV `start_row,start_col,goal_row,goal_col`.
    pub offline_pairs: String,
    /// Start cell of the train and test tasks.
    pub start: [i64; 2],
    /// Shift between grid cells and state coordinates: the wall of cell (r, c) is centred at (r − offset, c − offset).
    pub coordinate_offset: f64,
    /// Radius of the point-mass sphere.
    pub ball_radius: f64,
    /// Density of the sphere (mass = 4/3·π·r³·density).
    pub density: f64,
    /// Actuator gear: force = gear · action.
    pub gear: f64,
    /// Joint damping on each axis, integrated implicitly as MuJoCo's Euler integrator does.
    pub joint_damping: f64,
    /// Physics step, one per env step.
    pub dt: f64,
    /// Velocity is clipped to ±this before each step (D4RL's `clip_velocity`).
    pub velocity_clip: f64,
    /// Start position noise: U(−n, n) per axis around the start cell.
    pub start_noise: f64,
    /// Start velocity noise: std · N(0, 1) per axis.
    pub start_velocity_std: f64,
    /// The goal is reached when the distance to it is at most this; reward 1 and the episode ends.
    pub success_radius: f64,
    /// Time limit in env steps.
    pub max_steps: usize,
    /// The waypoint oracle that produces the offline data.
    pub oracle: OracleConfig,
}

impl Default for Maze2dConfig {
    fn default() -> Self {
        Maze2dConfig {
            layout: "maze2d/layout-20x20.txt".into(),
            train_goals: "maze2d/train-goals.csv".into(),
            test_goals: "maze2d/test-goals.csv".into(),
            offline_pairs: "maze2d/offline-pairs.csv".into(),
            start: [10, 10],
            coordinate_offset: 0.2,
            ball_radius: 0.1,
            density: 1000.0,
            gear: 100.0,
            joint_damping: 1.0,
            dt: 0.01,
            velocity_clip: 5.0,
            start_noise: 0.1,
            start_velocity_std: 0.1,
            success_radius: 1.0,
            max_steps: 2000,
            oracle: OracleConfig::default(),
        }
    }
}

/// D4RL's `WaypointController` with a planner that always reaches the start (SPEC §3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OracleConfig {
    /// Discount of the grid Q-iteration.
    pub discount: f64,
    /// Proportional gain on (waypoint − position).
    pub p_gain: f64,
    /// Gain on the velocity (D4RL: −1).
    pub d_gain: f64,
    /// A waypoint is reached within this distance.
    pub solve_threshold: f64,
    /// ... and when the last step moved less than this.
    pub velocity_threshold: f64,
    /// Intermediate waypoints are their cell minus U(0, 1)·jitter per axis.
    pub waypoint_jitter: f64,
}

impl Default for OracleConfig {
    fn default() -> Self {
        OracleConfig { discount: 0.99, p_gain: 10.0, d_gain: -1.0, solve_threshold: 0.1, velocity_threshold: 0.1, waypoint_jitter: 0.2 }
    }
}

impl Maze2dConfig {
    /// Checks every numeric setting; file contents are checked when they are loaded.
    pub fn validate(&self) -> Result<(), EnvError> {
        positive("maze2d.ball_radius", self.ball_radius)?;
        if self.ball_radius >= 0.5 {
            return Err(EnvError::setting("maze2d.ball_radius", "must be < 0.5 (half a cell)"));
        }
        positive("maze2d.density", self.density)?;
        positive("maze2d.gear", self.gear)?;
        non_negative("maze2d.joint_damping", self.joint_damping)?;
        positive("maze2d.dt", self.dt)?;
        positive("maze2d.velocity_clip", self.velocity_clip)?;
        non_negative("maze2d.start_noise", self.start_noise)?;
        if self.start_noise >= 0.5 {
            return Err(EnvError::setting("maze2d.start_noise", "must be < 0.5 (the start stays in its cell)"));
        }
        non_negative("maze2d.start_velocity_std", self.start_velocity_std)?;
        positive("maze2d.success_radius", self.success_radius)?;
        if !self.coordinate_offset.is_finite() || self.coordinate_offset.abs() >= 0.5 {
            return Err(EnvError::setting("maze2d.coordinate_offset", "must be in (-0.5, 0.5)"));
        }
        if self.max_steps == 0 {
            return Err(EnvError::setting("maze2d.max_steps", "must be at least 1"));
        }
        let o = &self.oracle;
        if !(o.discount > 0.0 && o.discount < 1.0) {
            return Err(EnvError::setting("maze2d.oracle.discount", format!("must be in (0, 1), got {}", o.discount)));
        }
        positive("maze2d.oracle.p_gain", o.p_gain)?;
        if !o.d_gain.is_finite() {
            return Err(EnvError::setting("maze2d.oracle.d_gain", "must be finite"));
        }
        positive("maze2d.oracle.solve_threshold", o.solve_threshold)?;
        positive("maze2d.oracle.velocity_threshold", o.velocity_threshold)?;
        non_negative("maze2d.oracle.waypoint_jitter", o.waypoint_jitter)?;
        Ok(())
    }

    /// Mass of the sphere, as MuJoCo computes it from the geom.
    pub fn mass(&self) -> f64 {
        4.0 / 3.0 * std::f64::consts::PI * self.ball_radius.powi(3) * self.density
    }
}

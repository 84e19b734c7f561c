//! The Maze2D expert: D4RL's waypoint controller (jittered waypoints along the planned grid path, PD control).

use rand::{Rng, RngExt};

use super::config::OracleConfig;
use crate::EnvError;
use crate::grid::MazeLayout;
use crate::grid::plan_path;

/// D4RL's `WaypointController`, planned once per episode.
#[derive(Debug, Clone)]
pub struct WaypointOracle {
    cfg: OracleConfig,
    waypoints: Vec<[f64; 2]>,
    next: usize,
    prev_pos: [f64; 2],
    target: [f64; 2],
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// The grid cell of a state position (D4RL's `gridify_state`).
pub fn cell_of(pos: [f64; 2]) -> [i64; 2] {
    [pos[0].round() as i64, pos[1].round() as i64]
}

impl WaypointOracle {
    /// Plans from the cell of `pos` to `goal`; intermediate waypoints are jittered with `rng`.
    pub fn plan(cfg: &OracleConfig, layout: &MazeLayout, pos: [f64; 2], goal: [i64; 2], rng: &mut impl Rng) -> Result<Self, EnvError> {
        let start = cell_of(pos);
        let path = plan_path(layout, start, goal, cfg.discount)?;
        let target = [goal[0] as f64, goal[1] as f64];
        let mut waypoints: Vec<[f64; 2]> = path
            .iter()
            .map(|&c| {
                if c == goal {
                    target
                } else {
                    let jx: f64 = rng.random();
                    let jy: f64 = rng.random();
                    [c[0] as f64 - jx * cfg.waypoint_jitter, c[1] as f64 - jy * cfg.waypoint_jitter]
                }
            })
            .collect();
        if waypoints.is_empty() {
            waypoints.push(target);
        }
        Ok(WaypointOracle { cfg: cfg.clone(), waypoints, next: 0, prev_pos: [start[0] as f64, start[1] as f64], target })
    }

    /// The waypoints of this episode, the goal last.
    pub fn waypoints(&self) -> &[[f64; 2]] {
        &self.waypoints
    }

    /// The action for the current position and velocity: `clip(p_gain·(w − p) + d_gain·v, −1, 1)`.
    pub fn act(&mut self, pos: [f64; 2], vel: [f64; 2]) -> [f64; 2] {
        let c = &self.cfg;
        let moved = dist(self.prev_pos, pos);
        let solved = dist(pos, self.target) < c.solve_threshold && moved < c.velocity_threshold;
        let waypoint = if solved { self.target } else { self.waypoints[self.next] };
        let action = [
            (c.p_gain * (waypoint[0] - pos[0]) + c.d_gain * vel[0]).clamp(-1.0, 1.0),
            (c.p_gain * (waypoint[1] - pos[1]) + c.d_gain * vel[1]).clamp(-1.0, 1.0),
        ];
        if !solved && dist(pos, waypoint) < c.solve_threshold && moved < c.velocity_threshold && self.next + 1 < self.waypoints.len() {
            self.next += 1;
        }
        self.prev_pos = pos;
        action
    }
}

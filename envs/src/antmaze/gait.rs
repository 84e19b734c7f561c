//! The AntMaze oracle with no learned weights: a diagonal trot steered in the torso frame toward the next cell of a breadth-first plan.

use rand::RngExt;

use super::config::GaitConfig;
use super::maze::MazeFrame;
use crate::grid::{MazeLayout, distances_to};
use sisl_core::rng::{SislRng, seeded};

/// One leg: the qpos indices of its hip and ankle, its planar angle around the torso and the
/// sign of its ankle range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leg {
    pub hip: usize,
    pub ankle: usize,
    pub angle: f64,
    pub ankle_sign: f64,
}

/// The torso's yaw from a (w, x, y, z) quaternion.
pub fn yaw(q: &[f32]) -> f64 {
    let (w, x, y, z) = (q[0] as f64, q[1] as f64, q[2] as f64, q[3] as f64);
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

/// The trot's joint targets (qpos-indexed, 15 long) at time `t` for a unit direction `d_body` in
/// the torso frame: legs 1 and 3 in phase, 2 and 4 in anti-phase; each hip swings
/// `A·(d_body·t_i)·cos φ` along its leg's tangent `t_i`, each ankle lifts in the swing half.
pub fn trot_targets(cfg: &GaitConfig, legs: &[Leg; 4], t: f64, d_body: [f64; 2], amplitude_scale: f64) -> [f64; 15] {
    let mut target = [0.0; 15];
    let amp = cfg.hip_amplitude.to_radians() * amplitude_scale;
    let (stance, lift) = (cfg.ankle_stance.to_radians(), cfg.ankle_lift.to_radians());
    for (i, leg) in legs.iter().enumerate() {
        let phase = std::f64::consts::TAU * cfg.frequency * t + if i % 2 == 0 { 0.0 } else { std::f64::consts::PI };
        let tangent = [-leg.angle.sin(), leg.angle.cos()];
        let along = cfg.direction * (d_body[0] * tangent[0] + d_body[1] * tangent[1]);
        target[leg.hip] = amp * along * phase.cos();
        target[leg.ankle] = leg.ankle_sign * (stance + (lift - stance) * (-phase.sin()).max(0.0));
    }
    target
}

/// The oracle for one episode: the goal, the breadth-first distances to it, the current waypoint.
pub struct GaitOracle {
    cfg: GaitConfig,
    frame: MazeFrame,
    legs: [Leg; 4],
    /// Actuator m drives qpos index `drives[m]`.
    drives: [usize; 8],
    goal: [f64; 2],
    goal_cell: [i64; 2],
    dist: Vec<Option<u32>>,
    cols: i64,
    waypoint: Option<([i64; 2], [f64; 2])>,
    t: f64,
    dt: f64,
    rng: SislRng,
}

impl GaitOracle {
    /// Plans toward `goal_cell` on `layout`; `dt` is the env step, `seed` drives the waypoint jitter.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        cfg: &GaitConfig,
        frame: MazeFrame,
        legs: [Leg; 4],
        drives: [usize; 8],
        layout: &MazeLayout,
        goal_cell: [i64; 2],
        dt: f64,
        seed: u64,
    ) -> Self {
        GaitOracle {
            cfg: cfg.clone(),
            goal: frame.centre(goal_cell),
            frame,
            legs,
            drives,
            goal_cell,
            dist: distances_to(layout, goal_cell),
            cols: layout.cols() as i64,
            waypoint: None,
            t: 0.0,
            dt,
            rng: seeded(seed, 0),
        }
    }

    /// The point the ant heads for from `pos`: the goal in its cell, else the centre of the
    /// neighbouring cell one step nearer, jittered once per cell change.
    fn target(&mut self, pos: [f64; 2]) -> [f64; 2] {
        let cell = self.frame.cell_of(pos);
        if cell == self.goal_cell {
            return self.goal;
        }
        let d = |c: [i64; 2]| {
            if c[0] < 0 || c[1] < 0 || c[1] >= self.cols {
                None
            } else {
                self.dist.get((c[0] * self.cols + c[1]) as usize).copied().flatten()
            }
        };
        let here = d(cell);
        let next = [[0, -1], [0, 1], [-1, 0], [1, 0]]
            .iter()
            .map(|m| [cell[0] + m[0], cell[1] + m[1]])
            .filter_map(|c| d(c).map(|v| (v, c)))
            .filter(|(v, _)| here.is_none_or(|h| *v < h))
            .min_by_key(|(v, _)| *v)
            .map(|(_, c)| c);
        let Some(next) = next else { return self.goal };
        match self.waypoint {
            Some((c, p)) if c == next => p,
            _ => {
                let j = self.cfg.waypoint_jitter;
                let centre = self.frame.centre(next);
                let rng = &mut self.rng;
                let mut jitter = || if j > 0.0 { rng.random_range(-j..j) } else { 0.0 };
                let p = [centre[0] + jitter(), centre[1] + jitter()];
                self.waypoint = Some((next, p));
                p
            }
        }
    }

    /// The action (8 values in [−1, 1], actuator order) for a 29-D observation.
    pub fn act(&mut self, obs: &[f32], out: &mut [f32]) {
        let pos = [obs[0] as f64, obs[1] as f64];
        let target = self.target(pos);
        let (dx, dy) = (target[0] - pos[0], target[1] - pos[1]);
        let n = (dx * dx + dy * dy).sqrt().max(1e-9);
        let (c, s) = ((-yaw(&obs[3..7])).cos(), (-yaw(&obs[3..7])).sin());
        let d_body = [(c * dx - s * dy) / n, (s * dx + c * dy) / n];
        let ramp = if self.cfg.ramp > 0.0 { (self.t / self.cfg.ramp).min(1.0) } else { 1.0 };
        let q_target = trot_targets(&self.cfg, &self.legs, self.t, d_body, ramp);
        for (m, q) in self.drives.iter().enumerate() {
            let (angle, rate) = (obs[*q] as f64, obs[15 + *q - 1] as f64);
            out[m] = (self.cfg.kp * (q_target[*q] - angle) - self.cfg.kd * rate).clamp(-1.0, 1.0) as f32;
        }
        self.t += self.dt;
    }
}

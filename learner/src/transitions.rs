//! Cuts a received episode into high-level transitions: one per skill, the reward summed over its H_s steps, done only on a true terminal.

use sisl_protocol::ReceivedTrajectory;

use crate::buffer::HlLayout;

/// The rows `[s, z, Σr, done, s']` of `traj`, appended to `out`; returns how many.
pub fn high_level_rows(traj: &ReceivedTrajectory, layout: HlLayout, horizon: usize, action_dim: usize, out: &mut Vec<f32>) -> usize {
    let len = traj.len();
    let s = layout.state;
    let skills = len.div_ceil(horizon);
    for k in 0..skills {
        let (t0, t1) = (k * horizon, ((k + 1) * horizon).min(len));
        let reward: f32 = (t0..t1).map(|t| traj.row(t)[s + action_dim]).sum();
        let done = traj.row(t1 - 1)[s + action_dim + 1];
        out.extend_from_slice(traj.state(t0));
        out.extend_from_slice(traj.skill(k));
        out.push(reward);
        out.push(done);
        out.extend_from_slice(traj.state(t1));
    }
    skills
}

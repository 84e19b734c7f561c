//! Cuts a received episode into high-level transitions (one per skill, the reward summed over its H_s steps, done only on a true terminal), low-level transitions for π_imp, and the trajectory `B_on` keeps.

use sisl_core::replay::OnlineTrajectory;
use sisl_protocol::TrajectoryView;

use crate::buffer::RowLayout;

/// The rows `[s, z, Σr, done, s']` of `traj`, appended to `out`; returns how many.
pub fn high_level_rows(traj: &TrajectoryView, layout: RowLayout, horizon: usize, action_dim: usize, out: &mut Vec<f32>) -> usize {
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

/// The rows `[s, a, r, done, s']` of every step of `traj` (π_imp's buffer `B_imp^i`), appended to
/// `out`; returns how many.
pub fn low_level_rows(traj: &TrajectoryView, state: usize, action: usize, out: &mut Vec<f32>) -> usize {
    let len = traj.len();
    for t in 0..len {
        out.extend_from_slice(&traj.row(t)[..state + action + 2]);
        out.extend_from_slice(traj.state(t + 1));
    }
    len
}

/// `traj` as `B_on` keeps it: states, actions and rewards of its steps, cut after the last
/// rewarded step, its return discounted by `gamma` (the learner and the skill-trainer both cut
/// an episode with this).
pub fn online_trajectory(traj: &TrajectoryView, gamma: f64) -> OnlineTrajectory {
    let (h, d) = (traj.header(), traj.dims);
    let rows = (0..traj.len()).map(|t| traj.row(t));
    OnlineTrajectory::from_rows(h.episode, h.ret as f64, gamma, (d.state, d.action), rows, traj.final_state())
}

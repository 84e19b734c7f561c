//! Moving the hand through the env's own action — toward a point (a bounded step along the way, IK with the hand's orientation held) or toward a planned joint configuration — with the servo's sag compensated, as the "velocity" action the env expects: the oracle's motion primitives.

use rapier3d_f64::prelude::*;

use super::kinematics::{ARM, ArmKinematics};
use super::model::ROBOT_DOFS;

/// How the hand is moved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReachConfig {
    /// The farthest the hand's target moves in one step, m.
    pub max_step: f64,
    /// Weight of the hand's orientation error in the IK, m per rad.
    pub rotation_weight: f64,
    /// The IK's pull toward the reset posture, m-equivalent per rad: short reaches in a row would
    /// otherwise walk the arm into its joint limits.
    pub posture: f64,
    /// Servo-sag compensation: the joint target is pushed past the IK solution by this times the
    /// joint's remaining error, where that error is below `compensation_range` rad.
    pub compensation: f64,
    pub compensation_range: f64,
    /// Cancel gravity's sag at the target (the servo's target set past it by the sag it would settle
    /// at, from the arm's kinematics and masses). Off by default: the scripts' waypoints were tuned
    /// on the sagging arm, and the oracle chained over the offline tasks did worse with it (docs/kitchen.md).
    pub gravity: bool,
    /// The env's action semantics: desired velocity per unit action (rad/s) and the step's duration (s).
    pub action_scale: f64,
    pub step_duration: f64,
}

impl Default for ReachConfig {
    fn default() -> Self {
        ReachConfig {
            max_step: 0.05,
            rotation_weight: 0.3,
            posture: 0.03,
            compensation: 1.5,
            compensation_range: 0.15,
            gravity: false,
            action_scale: 2.0,
            step_duration: 0.08,
        }
    }
}

/// The action that moves the hand from its pose at the true joint angles `q` toward `target` with
/// orientation `rotation`, given the observed joint angles `observed` (the env re-bases its servo
/// targets on them), and the finger opening `finger` (m, each).
pub fn reach_action(
    arm: &ArmKinematics,
    cfg: &ReachConfig,
    q: &[f64; ARM],
    observed: &[f64; ROBOT_DOFS],
    target: Vector,
    rotation: Rotation,
    finger: f64,
) -> [f32; ROBOT_DOFS] {
    let hand = arm.end_effector(q).translation;
    let to_go = target - hand;
    let waypoint = if to_go.length() > cfg.max_step { hand + to_go * (cfg.max_step / to_go.length()) } else { target };
    let solved = arm.solve(q, waypoint, Some(rotation), cfg.rotation_weight, cfg.posture, 1e-5, 60).q;
    servo_action(arm, cfg, q, observed, &solved, finger)
}

/// The action that moves the joints from `q` straight toward `goal` in joint space, at most
/// `max_step` rad per joint per step (the way from a far pose to a planned one, where IK from the
/// current pose would stall on a limit).
pub fn joint_action(
    arm: &ArmKinematics,
    cfg: &ReachConfig,
    q: &[f64; ARM],
    observed: &[f64; ROBOT_DOFS],
    goal: &[f64; ARM],
    max_step: f64,
    finger: f64,
) -> [f32; ROBOT_DOFS] {
    let next: [f64; ARM] = std::array::from_fn(|i| q[i] + (goal[i] - q[i]).clamp(-max_step, max_step));
    servo_action(arm, cfg, q, observed, &next, finger)
}

/// The env's action for joint targets `solved` (gravity's sag and the servo's lag compensated) and
/// the finger opening.
fn servo_action(
    arm: &ArmKinematics,
    cfg: &ReachConfig,
    q: &[f64; ARM],
    observed: &[f64; ROBOT_DOFS],
    solved: &[f64; ARM],
    finger: f64,
) -> [f32; ROBOT_DOFS] {
    let per_unit = cfg.action_scale * cfg.step_duration;
    let sag = if cfg.gravity { arm.servo_sag(solved) } else { [0.0; ARM] };
    std::array::from_fn(|i| {
        let want = if i < ARM {
            let err = solved[i] - q[i];
            solved[i] - sag[i] + if err.abs() < cfg.compensation_range { cfg.compensation * err } else { 0.0 }
        } else {
            finger
        };
        ((want - observed[i]) / per_unit).clamp(-1.0, 1.0) as f32
    })
}

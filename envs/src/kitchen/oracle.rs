//! The kitchen's scripted oracle: the seven scripts (scripts.rs) run stage by stage through the env's own action — planned starts, IK reaches, holds — chained with a homing between subtasks, a stalled stage restarting its subtask.

use std::sync::Arc;

use rapier3d_f64::prelude::*;
use sisl_core::rng::SislRng;

mod scripts;

use scripts::{Command, GRIP, View};

use super::env::KitchenWorld;
use super::kinematics::{ARM, ArmKinematics};
use super::model::{HANDLE_SITES, ROBOT_DOFS};
use super::physics::{KitchenSim, NQ, NV};
use super::reach::{ReachConfig, joint_action, reach_action};
use super::tasks::{KitchenTask, OrderedCredit};
use crate::expert::Expert;
use crate::{EnvError, TaskSet};

/// Fingers open and closed (finger targets, m each).
const OPEN: f64 = 0.04;
const CLOSED: f64 = 0.0;
/// Homing between subtasks first backs the hand up and away for at most this many steps.
const HOME_CLEAR_STEPS: usize = 8;
/// Homing between subtasks ends with every joint this near the next script's planned start (rad),
/// toward which it goes for at most `HOME_DIRECT_STEPS` steps before it makes for the reset posture.
const HOME_WITHIN: f64 = 0.3;
const HOME_DIRECT_STEPS: usize = 30;
/// A Cartesian way between two scripts (`KitchenOracle::way_in`) gives up on its point after this many steps.
const VIA_STEPS: usize = 40;
/// A stalled stage moves on instead of restarting when its subtask is done this far inside the
/// completion distance.
const DONE_MARGIN: f64 = 0.02;

/// The largest joint difference between two arm configurations (rad).
fn joint_gap(a: &[f64; ARM], b: &[f64; ARM]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// The scripted oracle, one episode at a time.
pub struct KitchenOracle {
    world: Arc<KitchenWorld>,
    arm: ArmKinematics,
    reach: ReachConfig,
    /// The hand's orientation at reset (approach along +y, fingers opening along x) and pointing down
    /// with the fingers opening along y (for the kettle's handle).
    level: Rotation,
    down: Rotation,
    /// For the slide door's push (`scripts::slide_rotation`).
    slide: Rotation,
    planner: KitchenSim,
    /// For each of the model's subtasks, the arm's planned configurations in front of its handle and
    /// at it.
    planned: Vec<[[f64; ARM]; 2]>,
    q: [f64; NQ],
    task: Option<KitchenTask>,
    /// The subtask being worked on (index into the task), its stage and the steps spent in it.
    current: usize,
    stage: usize,
    stage_steps: usize,
    /// Where the hand was when the stage began (retreats and lifts are relative to it).
    stage_start: Vector,
    /// Going back toward the reset posture after a finished subtask.
    homing: bool,
    /// Steps in a row the hand has been within the current script's start.
    at_start: usize,
    /// The current script's start is reached in Cartesian space (not along its planned joint path).
    cartesian_start: bool,
    /// The env's own credit, kept from the observations it gives: a motion stops once its subtask is credited.
    credit: Option<OrderedCredit>,
}

impl KitchenOracle {
    pub fn new(world: Arc<KitchenWorld>) -> Self {
        let arm = ArmKinematics::new(&world.model);
        let q0: [f64; ARM] = std::array::from_fn(|i| world.model.init_qpos[i]);
        let level = arm.end_effector(&q0).rotation;
        // Pointing down, fingers along y: of the two hand turns that give it, the one the arm reaches
        // above the kettle's handle.
        let handle = &world.model.init_qpos[23..26];
        let above = Vector::new(handle[0], handle[1], handle[2] + 0.259 + GRIP + 0.12);
        let down = [-1.0, 1.0]
            .map(|s| {
                Rotation::from_axis_angle(Vector::Z, s * std::f64::consts::FRAC_PI_2)
                    * Rotation::from_axis_angle(Vector::X, -std::f64::consts::FRAC_PI_2)
                    * level
            })
            .into_iter()
            .min_by(|a, b| {
                let err = |r: &Rotation| {
                    let p = arm.plan(above, *r, 8);
                    p.position_error + 0.1 * p.rotation_error
                };
                err(a).total_cmp(&err(b))
            })
            .expect("two candidates");
        let planner = KitchenSim::new(&world.model, 1);
        let q = std::array::from_fn(|i| world.model.init_qpos[i]);
        let mut oracle = KitchenOracle {
            arm,
            reach: ReachConfig { action_scale: world.config.action_scale, step_duration: world.step_duration(), ..ReachConfig::default() },
            level,
            down,
            slide: scripts::slide_rotation(level),
            planner,
            q,
            task: None,
            current: 0,
            stage: 0,
            stage_steps: 0,
            stage_start: Vector::ZERO,
            homing: false,
            at_start: 0,
            cartesian_start: false,
            credit: None,
            planned: vec![],
            world,
        };
        // Each script's start, planned from the reset state (every object closed, the kettle on its burner).
        let view = oracle.view(Vector::ZERO);
        // The configuration at the handle by random restarts (continuing from the reset pose pins
        // joint 2 on its limit), the one in front of it continued back from there.
        oracle.planned = (0..oracle.world.model.subtasks.len())
            .map(|k| {
                let script = oracle.script(k);
                let (at, rotation, _, _) = oracle.grasp_pose(&view, script);
                let grasp = oracle.arm.plan(at, rotation, 24).q;
                let (front, rotation, _) = oracle.pre_pose(&view, script);
                [oracle.arm.solve(&grasp, front, Some(rotation), 1.0, 0.0, 1e-6, 300).q, grasp]
            })
            .collect();
        oracle
    }

    /// The arm's planned configuration at the start of subtask `k`'s script.
    pub fn planned_start(&self, k: usize) -> [f64; ARM] {
        self.planned[k][0]
    }

    /// The arm's planned configuration at subtask `k`'s handle.
    pub fn planned_grasp(&self, k: usize) -> [f64; ARM] {
        self.planned[k][1]
    }

    /// The subtask index (into the task) being worked on, and its stage.
    pub fn progress(&self) -> (usize, usize) {
        (self.current, self.stage)
    }

    /// Ends the homing: the next subtask's first stage, from the hand at `hand`.
    fn start_next(&mut self, hand: Vector) {
        self.homing = false;
        self.current += 1;
        (self.stage, self.stage_steps, self.stage_start) = (0, 0, hand);
    }

    /// Moves to the next stage.
    fn advance(&mut self, hand: Vector) {
        self.stage += 1;
        (self.stage_steps, self.at_start) = (0, 0);
        self.stage_start = hand;
    }

    /// A stage that reaches `to`: done within `tolerance` m.
    fn reach_to(&mut self, v: &View, to: Vector, rotation: Rotation, finger: f64, tolerance: f64, max_step: f64) -> Command {
        if (v.hand - to).length() < tolerance {
            self.advance(v.hand);
        }
        Command { to, rotation, finger, max_step, planned: None }
    }

    /// A stage that holds `to` for `steps` steps (the fingers closing or opening).
    fn hold(&mut self, v: &View, to: Vector, rotation: Rotation, finger: f64, steps: usize) -> Command {
        if self.stage_steps + 1 >= steps {
            self.advance(v.hand);
        }
        Command { to, rotation, finger, max_step: 0.03, planned: None }
    }

    /// Subtask `k` done in the true state, `margin` inside the completion distance.
    fn done_within(&self, k: usize, margin: f64) -> bool {
        let m = &self.world.model;
        OrderedCredit::goal_distance(m, k, |i| self.q[i]) < m.completion_threshold - margin
    }

    /// Subtask `k` credited by the env (by the observations given to `act`).
    fn credited(&self, k: usize) -> bool {
        self.credit.as_ref().is_some_and(|c| !c.remaining().contains(&k))
    }

    /// The true state with the hand at `hand` and the handles where the planner puts them.
    fn view(&self, hand: Vector) -> View {
        let sites = HANDLE_SITES.map(|(_, n)| self.planner.site_position(n).map_or(Vector::ZERO, |p| Vector::new(p[0], p[1], p[2])));
        View { q: self.q, hand, sites }
    }

    /// The hand's orientation now.
    fn rotation_now(&self) -> Rotation {
        let q: [f64; ARM] = std::array::from_fn(|i| self.q[i]);
        self.arm.end_effector(&q).rotation
    }
}

impl Expert for KitchenOracle {
    fn begin(&mut self, set: TaskSet, task: usize, _obs: &[f32], _rng: &mut SislRng) -> Result<(), EnvError> {
        let t = self.world.task(set, task)?;
        self.credit = Some(OrderedCredit::new(&t));
        self.task = Some(t);
        self.q = std::array::from_fn(|i| self.world.model.init_qpos[i]);
        (self.current, self.stage, self.stage_steps, self.homing) = (0, 0, 0, false);
        self.at_start = 0;
        self.cartesian_start = false;
        Ok(())
    }

    fn observe_state(&mut self, qpos: &[f64], qvel: &[f64]) {
        if let (Ok(q), Ok(v)) = (<[f64; NQ]>::try_from(qpos), <[f64; NV]>::try_from(qvel)) {
            self.q = q;
            self.planner.set_state(&q, &v);
        }
    }

    fn act(&mut self, obs: &[f32], out: &mut [f32]) {
        let task = self.task.expect("Expert::begin must be called after each reset");
        if let Some(credit) = self.credit.as_mut() {
            credit.credit(&self.world.model, obs);
        }
        let q7: [f64; ARM] = std::array::from_fn(|i| self.q[i]);
        let hand = self.arm.end_effector(&q7).translation;
        let observed: [f64; ROBOT_DOFS] = std::array::from_fn(|i| obs.get(i).copied().unwrap_or(0.0) as f64);
        let mut command = None;
        while self.current < task.subtasks.len() {
            if self.homing {
                // Between subtasks: up and back from where the subtask ended (clear of what it
                // moved), then in joint space to near the next script's planned start (the reset
                // posture after the last one).
                let rest = *self.arm.rest();
                let clear = self.stage_start + Vector::new(0.0, -0.08, 0.08);
                if self.stage_steps < HOME_CLEAR_STEPS && (hand - clear).length() > 0.03 {
                    command = Some(Command { to: clear, rotation: self.rotation_now(), finger: OPEN, max_step: 0.05, planned: None });
                    break;
                }
                // (after the hinge door, the slide's start by way of a point in front of it, in
                // Cartesian space: a joint-space way sweeps the fingers into the open door)
                let next = task.subtasks.get(self.current + 1).map(|&k| self.script(k));
                if let Some((via, rotation)) = next.and_then(|n| self.way_in(self.script(task.subtasks[self.current]), n, hand)) {
                    if (hand - via).length() > 0.03 && self.stage_steps < VIA_STEPS {
                        command = Some(Command { to: via, rotation, finger: CLOSED, max_step: 0.05, planned: None });
                        break;
                    }
                    self.cartesian_start = true;
                    self.start_next(hand);
                    continue;
                }
                // (by way of the reset posture if that does not get there in time: a joint-space path
                // can run into what the subtask just opened)
                let goal = match task.subtasks.get(self.current + 1) {
                    Some(&k) if self.stage_steps < HOME_DIRECT_STEPS => self.planned[k][0],
                    _ => rest,
                };
                if joint_gap(&goal, &q7) > HOME_WITHIN {
                    let home = self.arm.end_effector(&goal).translation;
                    command = Some(Command { to: home, rotation: self.level, finger: OPEN, max_step: 0.05, planned: Some((goal, 0.0)) });
                    break;
                }
                self.start_next(hand);
                continue;
            }
            let script = self.script(task.subtasks[self.current]);
            let view = self.view(hand);
            let before = self.stage;
            match self.command(&view, task.subtasks[self.current], script) {
                Some(c) => {
                    command = Some(c);
                    if self.stage == before {
                        break;
                    }
                }
                None => {
                    self.homing = true;
                    (self.stage_steps, self.stage_start) = (0, hand);
                }
            }
        }
        self.stage_steps += 1;
        // A stalled stage (the light switch's turn jams within a few steps when it jams at all, a
        // knob's way in stops on the bar's face, the way back after letting go against whatever the
        // arm leans on, so these give up sooner): if the subtask is done anyway (inside the completion
        // distance), let go and move on; otherwise start it again.
        if let Some(&k) =
            task.subtasks.get(self.current).filter(|&&k| !self.homing && self.stage_steps > self.script(k).stall_steps(self.stage))
        {
            if self.done_within(k, DONE_MARGIN) {
                self.homing = true;
                self.stage_start = hand;
            }
            (self.stage, self.stage_steps) = (0, 0);
        }
        let c = command.unwrap_or(Command { to: hand, rotation: self.rotation_now(), finger: OPEN, max_step: 0.03, planned: None });
        let cfg = ReachConfig { max_step: c.max_step, ..self.reach };
        // Close by, aim above the point by the hand's remaining sag (what the joint-space compensation
        // leaves), at most 2 cm.
        let offset = c.to - hand;
        let aim = if offset.length() < 0.04 { c.to + Vector::Z * offset.z.clamp(-0.02, 0.02) } else { c.to };
        let a = match c.planned {
            // (until the joints are near it or the hand within 3 cm of the point: what is left is
            // sag, which the Cartesian reach corrects)
            Some((goal, within)) if joint_gap(&goal, &q7) > within && offset.length() > 0.03 => {
                joint_action(&self.arm, &cfg, &q7, &observed, &goal, 0.12, c.finger)
            }
            _ => reach_action(&self.arm, &cfg, &q7, &observed, aim, c.rotation, c.finger),
        };
        for (o, x) in out.iter_mut().zip(a) {
            *o = x;
        }
    }
}

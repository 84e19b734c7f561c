//! The kitchen's scripted oracle: per subtask a few stages of hand waypoints relative to the object's handle (or along its hinge's arc, or twisting about a knob's axis), reached through the env's own action by `reach_action`, chained with a retreat between subtasks and restarted when a stage stalls.

use std::sync::Arc;

use rapier3d_f64::prelude::*;
use sisl_core::rng::SislRng;

use super::env::KitchenWorld;
use super::kinematics::{ARM, ArmKinematics};
use super::model::ROBOT_DOFS;
use super::physics::{GRIP_DEPTH, KitchenSim, NQ, NV};
use super::reach::{ReachConfig, joint_action, reach_action};
use super::tasks::KitchenTask;
use crate::expert::Expert;
use crate::{EnvError, TaskSet};

/// Fingers open and closed (finger targets, m each).
const OPEN: f64 = 0.04;
const CLOSED: f64 = 0.0;
/// The fingertips lie this far beyond the end-effector site along the approach: they press on a held bar.
const GRIP: f64 = GRIP_DEPTH;
/// Homing between subtasks first backs the hand up and away for at most this many steps.
const HOME_CLEAR_STEPS: usize = 8;
/// Homing between subtasks ends with every joint this near the reset posture (rad).
const HOME_WITHIN: f64 = 0.3;
/// A stage that has not finished after this many steps restarts its subtask.
const STALL_STEPS: usize = 40;

/// The kettle handle's bar radius.
const KETTLE_BAR: f64 = 0.032;

/// The light switch's pivot (its joint's anchor, axis z).
const LIGHT_PIVOT: [f64; 3] = [-0.4, 0.691, 2.28];

/// The pads' place beside the light switch's lever, `gap` from its axis on its +x side, 0.8 of the
/// way to its tip, the fingertips short of the hood and the knobs' discs behind it.
fn light_beside(v: &View, gap: f64) -> Vector {
    let pivot = Vector::new(LIGHT_PIVOT[0], LIGHT_PIVOT[1], LIGHT_PIVOT[2]);
    let along = (v.site("light_site") - pivot) * 0.8;
    let normal = Vector::new(-along.y, along.x, 0.0).normalize();
    // The fingertips (GRIP past the site) stay in front of the knobs' discs (y 0.657).
    pivot + along + normal * gap - Vector::Y * 0.055
}

/// What one subtask's script moves, read from the model's names.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Script {
    /// Twist a knob (its site on its axis) to past `until` (qpos `dof`).
    Knob { site: &'static str, dof: usize, until: f64 },
    /// Push the light switch's lever round its pivot.
    LightSwitch,
    /// Push the slide door's handle along +x.
    Slide,
    /// Grasp a door's handle and walk it round its hinge (`body` the door's, `dof` its qpos entry) to `until`.
    /// `planned_in`: reach the handle along the planned joint path (IK from in front stalls on a limit).
    Door { site: &'static str, hinge: [f64; 3], dof: usize, until: f64, bar: f64, planned_in: bool },
    /// Lift the kettle by its handle onto the back burner.
    Kettle,
}

/// Where the hand goes this step.
#[derive(Debug, Clone, Copy)]
struct Command {
    to: Vector,
    rotation: Rotation,
    finger: f64,
    max_step: f64,
    /// While some joint is farther than the distance (rad) from this planned configuration, move
    /// there in joint space instead.
    planned: Option<([f64; ARM], f64)>,
}

/// The handles the scripts aim at.
const SITES: [&str; 7] = ["knob2_site", "knob4_site", "light_site", "slide_site", "hinge_site2", "microhandle_site", "kettle_site"];

/// The true state the oracle plans on, with the handles' positions there.
struct View {
    q: [f64; NQ],
    hand: Vector,
    sites: [Vector; SITES.len()],
}

impl View {
    fn site(&self, name: &str) -> Vector {
        SITES.iter().position(|s| *s == name).map_or(Vector::ZERO, |i| self.sites[i])
    }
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
    /// Level, turned a quarter about the approach: the closed fingers 3.7 cm across instead of 5.2
    /// (the light switch's lever sits 1.9 cm beside the knobs' bars).
    edgewise: Rotation,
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
    /// Steps taken this episode.
    steps: usize,
    /// Going back toward the reset posture after a finished subtask.
    homing: bool,
}

impl KitchenOracle {
    pub fn new(world: Arc<KitchenWorld>) -> Self {
        let arm = ArmKinematics::new(&world.model);
        let q0: [f64; ARM] = std::array::from_fn(|i| world.model.init_qpos[i]);
        let level = arm.end_effector(&q0).rotation;
        // Pointing down, fingers along y: of the two hand turns that give it, the one the arm reaches
        // above the kettle's handle.
        let handle = world.model.init_qpos[23..26].to_vec();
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
        let light = planner.site_position("light_site").unwrap_or([0.0; 3]);
        let edgewise = [-1.0, 1.0]
            .map(|s| Rotation::from_axis_angle(Vector::Y, s * std::f64::consts::FRAC_PI_2) * level)
            .into_iter()
            .min_by(|a, b| {
                let err = |r: &Rotation| {
                    let p = arm.plan(Vector::new(light[0] + 0.06, light[1] - 0.1, light[2]), *r, 8);
                    p.position_error + 0.1 * p.rotation_error
                };
                err(a).total_cmp(&err(b))
            })
            .expect("two candidates");
        let q = std::array::from_fn(|i| world.model.init_qpos[i]);
        let mut oracle = KitchenOracle {
            arm,
            reach: ReachConfig { action_scale: world.config.action_scale, step_duration: world.step_duration(), ..ReachConfig::default() },
            level,
            down,
            edgewise,
            planner,
            q,
            task: None,
            current: 0,
            stage: 0,
            stage_steps: 0,
            stage_start: Vector::ZERO,
            steps: 0,
            homing: false,
            planned: vec![],
            world,
        };
        // Each script's start, planned from the reset state (every object closed, the kettle on its burner).
        let sites = SITES.map(|n| oracle.planner.site_position(n).map_or(Vector::ZERO, |p| Vector::new(p[0], p[1], p[2])));
        let view = View { q: oracle.q, hand: Vector::ZERO, sites };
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

    fn script(&self, subtask: usize) -> Script {
        match self.world.model.subtasks[subtask].name.as_str() {
            "bottom burner" => Script::Knob { site: "knob2_site", dof: 11, until: -0.8 },
            "top burner" => Script::Knob { site: "knob4_site", dof: 15, until: -0.8 },
            "light switch" => Script::LightSwitch,
            "slide cabinet" => Script::Slide,
            "hinge cabinet" => {
                Script::Door { site: "hinge_site2", hinge: [-0.224, 0.71, 2.6], dof: 21, until: 1.35, bar: 0.022, planned_in: false }
            }
            "microwave" => Script::Door {
                site: "microhandle_site",
                hinge: [-1.1276, 0.4549, 1.792],
                dof: 22,
                until: -0.55,
                bar: 0.02,
                planned_in: true,
            },
            _ => Script::Kettle,
        }
    }

    /// Moves to the next stage.
    fn advance(&mut self, hand: Vector) {
        self.stage += 1;
        self.stage_steps = 0;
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

    /// This step's command for the current subtask, or None when it is finished.
    fn command(&mut self, v: &View, subtask: usize, script: Script) -> Option<Command> {
        let back = Vector::new(0.0, -1.0, 0.0);
        let level = self.level;
        if self.stage == 0 {
            // In front of the handle: in joint space to the planned configuration while far.
            let (to, rotation, finger) = self.pre_pose(v, script);
            // (the light switch's narrow approach needs its start to 1.5 cm, a knob's to 2)
            let tolerance = match script {
                Script::LightSwitch => 0.015,
                Script::Knob { .. } => 0.02,
                _ => 0.035,
            };
            let mut c = self.reach_to(v, to, rotation, finger, tolerance, 0.05);
            c.planned = Some((self.planned[subtask][0], 0.1));
            return Some(c);
        }
        if self.stage == 1 {
            // At the handle: straight in by IK (from the planned configuration in front, continued
            // from the one at the handle); in joint space only if the hand is thrown far off.
            let (to, rotation, finger, tolerance) = self.grasp_pose(v, script);
            // A handle the assist holds is reached when the fingertips are on it.
            // (the env's rule, a little inside its radius).
            let radius = self.world.config.grasp_assist.map_or(0.0, |g| g.radius - 0.003);
            let held = self.held_site(script).is_some_and(|site| {
                let q7: [f64; ARM] = std::array::from_fn(|i| v.q[i]);
                let ee = self.arm.end_effector(&q7);
                (ee.translation + ee.rotation * Vector::Z * GRIP - v.site(site)).length() < radius
            });
            let mut c = self.reach_to(v, to, rotation, finger, tolerance, 0.03);
            if held && self.stage == 1 {
                self.advance(v.hand);
            }
            let within = if matches!(script, Script::Door { planned_in: true, .. } | Script::LightSwitch) { 0.03 } else { 0.5 };
            c.planned = Some((self.planned[subtask][1], within));
            return Some(c);
        }
        Some(match (script, self.stage) {
            (Script::Knob { site, .. }, 2) => self.hold(v, v.site(site) + back * 0.045, level, CLOSED, 3),
            (Script::Knob { site, dof, until }, 3) => {
                // Twist about the knob's axis (world −y), leading the knob by 0.3 rad.
                let turn = (v.q[dof] - 0.5).max(-1.4);
                if v.q[dof] < until {
                    self.advance(v.hand);
                }
                let to = v.site(site) + back * 0.045;
                Command { to, rotation: Rotation::from_axis_angle(-Vector::Y, turn) * level, finger: CLOSED, max_step: 0.03, planned: None }
            }
            (Script::Knob { .. }, 4) => self.hold(v, self.stage_start, self.rotation_now(), OPEN, 2),
            (Script::Knob { .. } | Script::Slide | Script::LightSwitch, 5) => {
                self.reach_to(v, self.stage_start + back * 0.10, level, CLOSED, 0.03, 0.05)
            }
            (Script::LightSwitch, s) => {
                // Push the lever's +x side toward −x, round the pivot: the fingers beside the lever (its
                // radius 0.021, the closed fingers' half-width 0.0185 edgewise), short of the hood.
                let pivot = Vector::new(LIGHT_PIVOT[0], LIGHT_PIVOT[1], LIGHT_PIVOT[2]);
                let beside = |gap: f64| light_beside(v, gap);
                match s {
                    2..=4 => {
                        // Lead the lever by 0.35 rad round the pivot.
                        let lead = Rotation::from_axis_angle(Vector::Z, -0.35);
                        if v.q[17] < -0.6 {
                            self.stage = 4;
                            self.advance(v.hand);
                        }
                        let rotation = self.edgewise;
                        Command { to: pivot + lead * (beside(0.035) - pivot), rotation, finger: CLOSED, max_step: 0.03, planned: None }
                    }
                    _ => return None,
                }
            }
            (Script::Slide, s) => {
                let handle = v.site("slide_site");
                match s {
                    2..=4 => {
                        if v.q[19] > 0.2 {
                            self.stage = 4;
                            self.advance(v.hand);
                        }
                        Command { to: handle + Vector::new(0.15, 0.0, 0.0), rotation: level, finger: CLOSED, max_step: 0.03, planned: None }
                    }
                    _ => return None,
                }
            }
            (Script::Door { site, bar, .. }, 2) => self.hold(v, v.site(site) + back * (GRIP + bar + 0.003), level, CLOSED, 3),
            (Script::Door { hinge, dof, until, planned_in, .. }, 3) => {
                // Walk the held handle round the hinge, 0.25 rad ahead of the door. The ball joint
                // leaves the hand's orientation free: it turns with the door where the arm allows
                // (the hinge door), stays level where turning takes the reach it needs (the microwave).
                let hinge = Vector::new(hinge[0], hinge[1], hinge[2]);
                let ahead = until.signum() * 0.25;
                let turn = Rotation::from_axis_angle(Vector::Z, ahead);
                let to = hinge + turn * (v.hand - hinge);
                let rotation = if planned_in { level } else { Rotation::from_axis_angle(Vector::Z, v.q[dof] + ahead) * level };
                if (until > 0.0 && v.q[dof] > until) || (until < 0.0 && v.q[dof] < until) {
                    self.advance(v.hand);
                }
                Command { to, rotation, finger: CLOSED, max_step: 0.04, planned: None }
            }
            (Script::Door { .. }, 4) => self.hold(v, self.stage_start, self.rotation_now(), OPEN, 3),
            (Script::Door { .. }, 5) => {
                self.reach_to(v, self.stage_start + back * 0.08 + Vector::Z * 0.05, self.rotation_now(), OPEN, 0.03, 0.05)
            }
            (Script::Kettle, s) => {
                let handle = v.site("kettle_site");
                // Toward the back burner (the goal, y 0.75, is out of a downward hand's reach; y 0.60 is within
                // the 0.3 of it), the handle 0.259 above the kettle's origin.
                let drop = Vector::new(-0.24, 0.60, self.world.model.init_qpos[25] + 0.259);
                let down = self.down;
                match s {
                    2 => self.hold(v, handle + Vector::Z * (GRIP + KETTLE_BAR + 0.003), down, CLOSED, 3),
                    3 => self.reach_to(v, self.stage_start + Vector::Z * 0.08, down, CLOSED, 0.02, 0.04),
                    4 => self.reach_to(v, drop + Vector::Z * (GRIP + KETTLE_BAR + 0.08), down, CLOSED, 0.02, 0.04),
                    5 => self.reach_to(v, drop + Vector::Z * (GRIP + KETTLE_BAR + 0.01), down, CLOSED, 0.01, 0.03),
                    6 => self.hold(v, self.stage_start, down, OPEN, 3),
                    7 => self.reach_to(v, self.stage_start + Vector::Z * 0.10, down, OPEN, 0.03, 0.05),
                    _ => return None,
                }
            }
            _ => return None,
        })
    }

    /// Where each script starts: in front of (or above) its handle, the hand's orientation, the fingers.
    fn pre_pose(&self, v: &View, script: Script) -> (Vector, Rotation, f64) {
        let back = Vector::new(0.0, -1.0, 0.0);
        match script {
            Script::Knob { site, .. } => (v.site(site) + back * 0.10, self.level, OPEN),
            // In front, then straight in: the fingers clear the lever's tip by ~1 cm and knob 4's
            // bar (1.8 cm below the switch) by as much.
            Script::LightSwitch => (light_beside(v, 0.075) + back * 0.10, self.edgewise, CLOSED),
            Script::Slide => (v.site("slide_site") + Vector::new(-0.06, -0.12, 0.0), self.level, CLOSED),
            Script::Door { site, .. } => (v.site(site) + back * 0.12, self.level, OPEN),
            Script::Kettle => (v.site("kettle_site") + Vector::Z * (GRIP + 0.12), self.down, OPEN),
        }
    }

    /// Subtask `k` done in the true state, 0.02 inside the completion distance.
    fn done_with_margin(&self, k: usize) -> bool {
        let m = &self.world.model;
        let t = &m.subtasks[k];
        let d2: f64 = t.indices.iter().zip(&t.goal).map(|(&i, g)| (self.q[i] - g).powi(2)).sum();
        d2.sqrt() < m.completion_threshold - 0.02
    }

    /// The handle the grasp assist holds for this script, if it grasps.
    fn held_site(&self, script: Script) -> Option<&'static str> {
        match script {
            Script::Door { site, .. } => Some(site),
            Script::Kettle => Some("kettle_site"),
            _ => None,
        }
    }

    /// Where each script engages its handle (the hand, its orientation, the fingers) and how near
    /// counts as there.
    fn grasp_pose(&self, v: &View, script: Script) -> (Vector, Rotation, f64, f64) {
        let back = Vector::new(0.0, -1.0, 0.0);
        match script {
            Script::Knob { site, .. } => (v.site(site) + back * 0.045, self.level, OPEN, 0.012),
            Script::LightSwitch => (light_beside(v, 0.07), self.edgewise, CLOSED, 0.015),
            Script::Slide => (v.site("slide_site") + Vector::new(-0.06, 0.0, 0.0), self.level, CLOSED, 0.015),
            // Closed fingertips on the bar's near side.
            Script::Door { site, bar, .. } => (v.site(site) + back * (GRIP + bar + 0.003), self.level, CLOSED, 0.012),
            Script::Kettle => (v.site("kettle_site") + Vector::Z * (GRIP + KETTLE_BAR + 0.003), self.down, CLOSED, 0.012),
        }
    }

    /// The hand's orientation now.
    fn rotation_now(&self) -> Rotation {
        let q: [f64; ARM] = std::array::from_fn(|i| self.q[i]);
        self.arm.end_effector(&q).rotation
    }
}

impl Expert for KitchenOracle {
    fn begin(&mut self, set: TaskSet, task: usize, _obs: &[f32], _rng: &mut SislRng) -> Result<(), EnvError> {
        self.task = Some(self.world.task(set, task)?);
        self.q = std::array::from_fn(|i| self.world.model.init_qpos[i]);
        (self.current, self.stage, self.stage_steps, self.steps, self.homing) = (0, 0, 0, 0, false);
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
        let q7: [f64; ARM] = std::array::from_fn(|i| self.q[i]);
        let hand = self.arm.end_effector(&q7).translation;
        let observed: [f64; ROBOT_DOFS] = std::array::from_fn(|i| obs.get(i).copied().unwrap_or(0.0) as f64);
        let mut command = None;
        while self.current < task.subtasks.len() {
            if self.homing {
                // Between subtasks: up and back from where the subtask ended (clear of what it
                // moved), then in joint space to near the reset posture, where every script was
                // planned to start.
                let rest = *self.arm.rest();
                let clear = self.stage_start + Vector::new(0.0, -0.08, 0.08);
                if self.stage_steps < HOME_CLEAR_STEPS && (hand - clear).length() > 0.03 {
                    command = Some(Command { to: clear, rotation: self.rotation_now(), finger: OPEN, max_step: 0.05, planned: None });
                    break;
                }
                if (0..ARM).map(|i| (rest[i] - q7[i]).abs()).fold(0.0, f64::max) > HOME_WITHIN {
                    let home = self.arm.end_effector(&rest).translation;
                    command = Some(Command { to: home, rotation: self.level, finger: OPEN, max_step: 0.05, planned: Some((rest, 0.0)) });
                    break;
                }
                self.homing = false;
                self.current += 1;
                (self.stage, self.stage_steps, self.stage_start) = (0, 0, hand);
                continue;
            }
            let script = self.script(task.subtasks[self.current]);
            let sites = SITES.map(|n| self.planner.site_position(n).map_or(Vector::ZERO, |p| Vector::new(p[0], p[1], p[2])));
            let view = View { q: self.q, hand, sites };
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
        self.steps += 1;
        self.stage_steps += 1;
        if self.stage_steps > STALL_STEPS && !self.homing {
            // A stalled stage: if the subtask is done anyway (inside the completion distance),
            // let go and move on; otherwise start it again.
            let k = task.subtasks[self.current.min(task.subtasks.len() - 1)];
            if self.current < task.subtasks.len() && self.done_with_margin(k) {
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
        let far = |goal: &[f64; ARM], within: f64| (0..ARM).map(|i| (goal[i] - q7[i]).abs()).fold(0.0, f64::max) > within;
        let a = match c.planned {
            // (until the joints are near it or the hand within 3 cm of the point: what is left is
            // sag, which the Cartesian reach corrects)
            Some((goal, within)) if far(&goal, within) && offset.length() > 0.03 => {
                joint_action(&cfg, &q7, &observed, &goal, 0.12, c.finger)
            }
            _ => reach_action(&self.arm, &cfg, &q7, &observed, aim, c.rotation, c.finger),
        };
        for (o, x) in out.iter_mut().zip(a) {
            *o = x;
        }
    }
}

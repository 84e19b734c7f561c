//! The kitchen oracle's seven scripts: for each subtask, where the hand starts in front of its handle, where it engages it, and the stages that follow — a knob twisted about its axis, the light switch's lever swept round, the slide door pushed, a held door walked round its hinge, the held kettle carried.

use rapier3d_f64::prelude::*;

use super::{CLOSED, KitchenOracle, OPEN};
use crate::kitchen::kinematics::ARM;
use crate::kitchen::model::HANDLE_SITES;
use crate::kitchen::physics::{GRIP_DEPTH, NQ};

/// The fingertips lie this far beyond the end-effector site along the approach: they press on a held bar.
pub(super) const GRIP: f64 = GRIP_DEPTH;
/// The kettle handle's bar radius.
const KETTLE_BAR: f64 = 0.032;
/// The kettle's carry ends this far inside its completion distance, and setting it down takes at most
/// `KETTLE_SET_DOWN_STEPS` steps.
const KETTLE_MARGIN: f64 = 0.05;
const KETTLE_SET_DOWN_STEPS: usize = 6;

/// The light switch's pivot (MuJoCo's joint anchor, axis +z) and its lever's direction at angle 0
/// (toward the light site). The closed fingers (5.6 cm across) come in beside the lever's +x side
/// `LIGHT_SIDEWAYS` to its right, move onto it, then turn with it round the pivot as one body, the hand's
/// orientation turning too, `LIGHT_AHEAD` rad ahead of the lever: a push straight along −x jams (the
/// contact would have to slide along the lever against the fingers' friction of 1.0).
const LIGHT_PIVOT: [f64; 3] = [-0.40, 0.6907, 2.28];
const LIGHT_LEVER: [f64; 2] = [0.387, -0.922];
/// The fingertips' point on the lever: this far out from the pivot and beside its axis.
const LIGHT_RADIUS: f64 = 0.11;
const LIGHT_BESIDE: f64 = 0.05;
const LIGHT_SIDEWAYS: f64 = 0.07;
const LIGHT_AHEAD: f64 = 0.5;
/// The hand's turn lags the lever's angle by this much (rad).
const LIGHT_TURN_LAG: f64 = 0.1;

/// Where the hand (the end-effector site) goes for the fingertips to touch the lever's +x side at
/// switch angle `q`.
fn light_start(q: f64) -> Vector {
    let u = Rotation::from_axis_angle(Vector::Z, q) * Vector::new(LIGHT_LEVER[0], LIGHT_LEVER[1], 0.0);
    // (on the side the lever turns away from toward its negative limit)
    let side = Vector::new(-u.y, u.x, 0.0);
    let tip = Vector::new(LIGHT_PIVOT[0], LIGHT_PIVOT[1], LIGHT_PIVOT[2]) + u * LIGHT_RADIUS + side * LIGHT_BESIDE;
    tip - Vector::Y * GRIP
}

/// A knob's twist leads the knob by this much (rad): 0.5 took ~35 steps to turn a knob, 1.0 slips off
/// the bottom knob.
const KNOB_LEAD: f64 = 0.8;

/// A knob's start counts within 1.5 cm for this many steps of its stage, then within 2 cm: at 2 cm from
/// the start a finger lands on the bar's face now and then (86 of 100 offline episodes complete against
/// 93); at 1.5 cm throughout, the σ = 0.3 expert's did worse (3 against 8).
const KNOB_PRECISE_STEPS: usize = 8;

/// Where the hand's point goes to twist a knob: 4.5 cm in front of its site (the bar between the
/// pads), set off by `aim` (x, z).
fn knob_point(v: &View, site: &str, aim: [f64; 2]) -> Vector {
    v.site(site) + Vector::new(aim[0], -0.045, aim[1])
}

/// What one subtask's script moves, read from the model's names.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Script {
    /// Twist a knob (its site on its axis) to past `until` (qpos `dof`).
    /// `aim`: where the hand's point is set off the knob's site (z up, x away from the light switch's
    /// lever beside the top knob: a hand a little low and toward −x catches it with an open finger).
    Knob { site: &'static str, dof: usize, until: f64, aim: [f64; 2] },
    /// Push the light switch's lever round its pivot.
    LightSwitch,
    /// Push the slide door's handle along +x.
    Slide,
    /// Grasp a door's handle and walk it round its hinge (`body` the door's, `dof` its qpos entry) to `until`.
    /// `planned_in`: reach the handle along the planned joint path (IK from in front stalls on a limit);
    /// `front`: how far in front of the handle the script starts.
    Door { site: &'static str, hinge: [f64; 3], dof: usize, until: f64, bar: f64, planned_in: bool, front: f64 },
    /// Lift the kettle by its handle onto the back burner.
    Kettle,
}

/// The slide door's push: the fingertips start `SLIDE_BESIDE` left of its handle, the hand turned a
/// quarter turn about its approach (the palm upright, narrow along x) and `SLIDE_YAW` about z (the wrist to
/// the right of the fingers: the open hinge door's handle stands 5 cm left of a wrist straight behind
/// them). After the hinge door the hand comes by way of `SLIDE_VIA` (x, y from the slide's handle: 2 cm
/// left of it, 39 cm in front).
const SLIDE_BESIDE: f64 = 0.045;
const SLIDE_YAW: f64 = 0.3;
const SLIDE_VIA: [f64; 2] = [-0.02, -0.387];

/// A stage that has not finished after this many steps restarts its subtask (`Script::stall_steps`),
/// sooner for the light switch's turn, a knob's way in from its start (5.5 cm) and the way back after
/// letting go of a handle.
const STALL_STEPS: usize = 40;
const LIGHT_STALL_STEPS: usize = 15;
const KNOB_IN_STALL_STEPS: usize = 16;
const LET_GO_STALL_STEPS: usize = 12;

impl Script {
    /// How many steps `stage` of this script may take before it counts as stalled.
    pub(super) fn stall_steps(self, stage: usize) -> usize {
        match (self, stage) {
            (Script::LightSwitch, 3..) => LIGHT_STALL_STEPS,
            (Script::Knob { .. }, 1) => KNOB_IN_STALL_STEPS,
            // (the stages after letting go: `command` below numbers them)
            (Script::Knob { .. } | Script::Slide | Script::Door { .. }, 5) | (Script::Kettle, 7) => LET_GO_STALL_STEPS,
            _ => STALL_STEPS,
        }
    }
}

/// Where the hand goes this step.
#[derive(Debug, Clone, Copy)]
pub(super) struct Command {
    pub(super) to: Vector,
    pub(super) rotation: Rotation,
    pub(super) finger: f64,
    pub(super) max_step: f64,
    /// While some joint is farther than the distance (rad) from this planned configuration, move
    /// there in joint space instead.
    pub(super) planned: Option<([f64; ARM], f64)>,
}

/// The true state the oracle plans on, with the handles' positions there (in `HANDLE_SITES`' order).
pub(super) struct View {
    pub(super) q: [f64; NQ],
    pub(super) hand: Vector,
    pub(super) sites: [Vector; HANDLE_SITES.len()],
}

impl View {
    fn site(&self, name: &str) -> Vector {
        HANDLE_SITES.iter().position(|(_, s)| *s == name).map_or(Vector::ZERO, |i| self.sites[i])
    }
}

/// The hand's orientation for the slide door's push: a quarter turn about the `level` hand's approach
/// (the palm upright, narrow along x), turned `SLIDE_YAW` about z.
pub(super) fn slide_rotation(level: Rotation) -> Rotation {
    Rotation::from_axis_angle(Vector::Z, SLIDE_YAW) * Rotation::from_axis_angle(Vector::Y, std::f64::consts::FRAC_PI_2) * level
}

impl KitchenOracle {
    /// Where the hand goes, and how it is turned, on a Cartesian way from the end of script `from` to the
    /// start of `to`, where a joint-space way would sweep the arm through what `from` opened: after the
    /// hinge door, in front of the slide door's handle and right of the open door's handle.
    /// (The handles are read only where there is such a way.)
    pub(super) fn way_in(&self, from: Script, to: Script, hand: Vector) -> Option<(Vector, Rotation)> {
        match (from, to) {
            (Script::Door { planned_in: false, .. }, Script::Slide) => {
                Some((self.view(hand).site("slide_site") + Vector::new(SLIDE_VIA[0], SLIDE_VIA[1], 0.0), self.slide))
            }
            _ => None,
        }
    }

    pub(super) fn script(&self, subtask: usize) -> Script {
        match self.world.model.subtasks[subtask].name.as_str() {
            "bottom burner" => Script::Knob { site: "knob2_site", dof: 11, until: -0.8, aim: [0.01, 0.0] },
            "top burner" => Script::Knob { site: "knob4_site", dof: 15, until: -0.8, aim: [0.01, 0.015] },
            "light switch" => Script::LightSwitch,
            "slide cabinet" => Script::Slide,
            "hinge cabinet" => Script::Door {
                site: "hinge_site2",
                hinge: [-0.224, 0.71, 2.6],
                dof: 21,
                // (credited from 1.15; opened wider, its handle stands where the slide door's push needs the wrist)
                until: 1.2,
                bar: 0.022,
                planned_in: false,
                front: 0.18,
            },
            "microwave" => Script::Door {
                site: "microhandle_site",
                hinge: [-1.1276, 0.4549, 1.792],
                dof: 22,
                until: -0.55,
                bar: 0.02,
                planned_in: true,
                front: 0.12,
            },
            _ => Script::Kettle,
        }
    }

    /// This step's command for the current subtask, or None when it is finished.
    pub(super) fn command(&mut self, v: &View, subtask: usize, script: Script) -> Option<Command> {
        let back = Vector::new(0.0, -1.0, 0.0);
        let level = self.level;
        if self.stage == 0 {
            // In front of the handle: in joint space to the planned configuration while far.
            let (to, rotation, finger) = self.pre_pose(v, script);
            // (the light switch's narrow approach needs its start to 1.2 cm)
            let tolerance = match script {
                // (the bar is as wide as the open pads: a knob's start within 1.5 cm in the stage's first
                // `KNOB_PRECISE_STEPS` steps, 2 cm after, where the noisier experts' hand may not settle)
                Script::Knob { .. } if self.stage_steps < KNOB_PRECISE_STEPS => 0.015,
                Script::Knob { .. } => 0.02,
                Script::LightSwitch => 0.012,
                _ => 0.035,
            };
            // (on two steps in a row: a hand passing through on a fast joint-space move overshoots
            // by centimetres, onto the handle's face, where a knob's finger sticks on the bar's front)
            self.at_start = if (v.hand - to).length() < tolerance { self.at_start + 1 } else { 0 };
            let settled = self.at_start >= 2;
            let mut c = self.reach_to(v, to, rotation, finger, if settled { tolerance } else { 0.0 }, 0.05);
            // (or in Cartesian space after a way in: `KitchenOracle::way_in`)
            c.planned = (!self.cartesian_start).then_some((self.planned[subtask][0], 0.1));
            if self.stage != 0 {
                self.cartesian_start = false;
            }
            return Some(c);
        }
        if self.stage == 1 {
            // At the handle: straight in by IK (from the planned configuration in front, continued
            // from the one at the handle); in joint space only if the hand is thrown far off.
            let (to, rotation, finger, tolerance) = self.grasp_pose(v, script);
            // A handle the assist holds is reached when the fingertips are within the assist's radius
            // of it: the env's own rule. (Stopping 3 mm inside it, the oracle pressed on toward a
            // handle the closing fingers had already taken up to 4.5 cm away, into the held door,
            // until the stage gave up: 185 of 200 offline episodes complete, against 200.)
            let radius = self.world.config.grasp_assist.map_or(0.0, |g| g.radius);
            let held = self.held_site(script).is_some_and(|site| {
                let q7: [f64; ARM] = std::array::from_fn(|i| v.q[i]);
                let ee = self.arm.end_effector(&q7);
                (ee.translation + ee.rotation * Vector::Z * GRIP - v.site(site)).length() < radius
            });
            let mut c = self.reach_to(v, to, rotation, finger, tolerance, 0.03);
            if held && self.stage == 1 {
                self.advance(v.hand);
            }
            let within = if matches!(script, Script::Door { planned_in: true, .. }) { 0.03 } else { 0.5 };
            // (the light switch straight in: a joint-space detour would sweep the fingers into the lever's tip)
            // (nor the slide door's, the wrist beside the open hinge door's handle)
            c.planned = (!matches!(script, Script::LightSwitch | Script::Slide)).then_some((self.planned[subtask][1], within));
            return Some(c);
        }
        Some(match (script, self.stage) {
            (Script::Knob { site, aim, .. }, 2) => self.hold(v, knob_point(v, site, aim), level, CLOSED, 3),
            (Script::Knob { site, dof, until, .. }, 3) => {
                // Twist about the knob's axis (world −y), leading the knob by `KNOB_LEAD`, the hand's
                // axis on the knob's (`aim` only sets where the open fingers come in: twisted off the
                // axis, the pads had to carry the bar sideways and joint 7's servo saturated).
                let turn = (v.q[dof] - KNOB_LEAD).max(-1.4);
                if v.q[dof] < until || self.credited(subtask) {
                    self.advance(v.hand);
                }
                let to = knob_point(v, site, [0.0, 0.0]);
                Command { to, rotation: Rotation::from_axis_angle(-Vector::Y, turn) * level, finger: CLOSED, max_step: 0.03, planned: None }
            }
            (Script::Knob { .. }, 4) => self.hold(v, self.stage_start, self.rotation_now(), OPEN, 2),
            (Script::Knob { .. } | Script::Slide | Script::LightSwitch, 5) => {
                self.reach_to(v, self.stage_start + back * 0.10, level, CLOSED, 0.03, 0.05)
            }
            (Script::LightSwitch, 2) => {
                // Sideways onto the lever's +x side (a little past it, so that the push starts).
                let to = light_start(v.q[17]) - Vector::X * 0.01;
                if v.hand.x < to.x + 0.01 || v.q[17] < -0.05 {
                    self.advance(v.hand);
                }
                Command { to, rotation: level, finger: CLOSED, max_step: 0.03, planned: None }
            }
            (Script::LightSwitch, 3 | 4) => {
                // The hand as one with the lever round the pivot (its orientation turning too, so that
                // the fingers need not slide on it), `LIGHT_AHEAD` rad ahead of the lever.
                if v.q[17] < -0.55 || self.credited(subtask) {
                    self.stage = 4;
                    self.advance(v.hand);
                }
                let pivot = Vector::new(LIGHT_PIVOT[0], LIGHT_PIVOT[1], LIGHT_PIVOT[2]);
                let turn = Rotation::from_axis_angle(Vector::Z, v.q[17] - LIGHT_AHEAD);
                let to = pivot + turn * (light_start(0.0) - pivot);
                let rotation = Rotation::from_axis_angle(Vector::Z, v.q[17] - LIGHT_TURN_LAG) * level;
                Command { to, rotation, finger: CLOSED, max_step: 0.05, planned: None }
            }
            (Script::Slide, s) => {
                let handle = v.site("slide_site");
                match s {
                    2..=4 => {
                        if v.q[19] > 0.2 || self.credited(subtask) {
                            self.stage = 4;
                            self.advance(v.hand);
                        }
                        Command {
                            to: handle + Vector::new(0.15, 0.0, 0.0),
                            rotation: self.slide,
                            finger: CLOSED,
                            max_step: 0.03,
                            planned: None,
                        }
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
                if (until > 0.0 && v.q[dof] > until) || (until < 0.0 && v.q[dof] < until) || self.credited(subtask) {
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
                    4 => {
                        // (far enough once the kettle is well inside its completion distance: the back
                        // burner is at the edge of a downward hand's reach, where the carry stalls)
                        if self.stage_steps >= 4 && (self.done_within(subtask, KETTLE_MARGIN) || self.credited(subtask)) {
                            self.advance(v.hand);
                        }
                        self.reach_to(v, drop + Vector::Z * (GRIP + KETTLE_BAR + 0.08), down, CLOSED, 0.02, 0.04)
                    }
                    5 => {
                        // Set down where it is, for at most `KETTLE_SET_DOWN_STEPS` steps.
                        if self.stage_steps >= KETTLE_SET_DOWN_STEPS {
                            self.advance(v.hand);
                        }
                        let to = Vector::new(self.stage_start.x, self.stage_start.y, drop.z + GRIP + KETTLE_BAR + 0.01);
                        self.reach_to(v, to, down, CLOSED, 0.01, 0.03)
                    }
                    6 => self.hold(v, self.stage_start, down, OPEN, 3),
                    7 => self.reach_to(v, self.stage_start + Vector::Z * 0.10, down, OPEN, 0.03, 0.05),
                    _ => return None,
                }
            }
            _ => return None,
        })
    }

    /// Where each script starts: in front of (or above) its handle, the hand's orientation, the fingers.
    pub(super) fn pre_pose(&self, v: &View, script: Script) -> (Vector, Rotation, f64) {
        let back = Vector::new(0.0, -1.0, 0.0);
        match script {
            Script::Knob { site, aim, .. } => (knob_point(v, site, aim) + back * 0.055, self.level, OPEN),
            // In front of the lever and to its right, then straight in (clear of its tip and of knob 4's
            // bar), then sideways onto it.
            Script::LightSwitch => (light_start(v.q[17]) + Vector::new(LIGHT_SIDEWAYS, -0.10, 0.0), self.level, CLOSED),
            Script::Slide => {
                (v.site("slide_site") + Vector::new(-SLIDE_BESIDE, 0.0, 0.0) - self.slide * Vector::Z * 0.12, self.slide, CLOSED)
            }
            Script::Door { site, front, .. } => (v.site(site) + back * front, self.level, OPEN),
            Script::Kettle => (v.site("kettle_site") + Vector::Z * (GRIP + 0.12), self.down, OPEN),
        }
    }

    /// The handle the grasp assist holds for this script, if it grasps.
    pub(super) fn held_site(&self, script: Script) -> Option<&'static str> {
        match script {
            Script::Door { site, .. } => Some(site),
            Script::Kettle => Some("kettle_site"),
            _ => None,
        }
    }

    /// Where each script engages its handle (the hand, its orientation, the fingers) and how near
    /// counts as there.
    pub(super) fn grasp_pose(&self, v: &View, script: Script) -> (Vector, Rotation, f64, f64) {
        let back = Vector::new(0.0, -1.0, 0.0);
        match script {
            Script::Knob { site, aim, .. } => (knob_point(v, site, aim), self.level, OPEN, 0.012),
            Script::LightSwitch => (light_start(v.q[17]) + Vector::X * LIGHT_SIDEWAYS, self.level, CLOSED, 0.012),
            Script::Slide => (v.site("slide_site") + Vector::new(-SLIDE_BESIDE, 0.0, 0.0), self.slide, CLOSED, 0.015),
            // Closed fingertips on the bar's near side.
            Script::Door { site, bar, .. } => (v.site(site) + back * (GRIP + bar + 0.003), self.level, CLOSED, 0.012),
            Script::Kettle => (v.site("kettle_site") + Vector::Z * (GRIP + KETTLE_BAR + 0.003), self.down, CLOSED, 0.012),
        }
    }
}

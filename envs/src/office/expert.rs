//! The office's scripted expert: a port of SISL's `TableClean` over roboverse's state machines (pick-place to a target, drawer open, drawer close) in end-effector space, read from the observation alone.

use std::sync::Arc;

use rand_distr::{Distribution, Normal};
use rapier3d_f64::prelude::*;
use sisl_core::rng::SislRng;

use super::arm::euler_deg;
use super::env::{OBS_EE, OBS_GRIPPER_OPEN, OBS_HANDLE, OfficeWorld, drawer_opening};
use super::scene::{DRAWER_CLOSED_BELOW, DRAWER_OPENED, HANDLE_OFFSET, target_point};
use super::tasks::Organiser;
use crate::expert::Expert;
use crate::{EnvError, TaskSet};

/// TableClean's gains: action per metre of end-effector error, and per degree of Euler-angle error.
const XYZ_GAIN: f64 = 4.5;
const ANGLE_GAIN: f64 = 0.2;
/// The drawer policies' angle gain (roboverse's default 0.1).
const DRAWER_ANGLE_GAIN: f64 = 0.1;
/// How high above the handle the hand rises after closing the drawer, before it heads back (m).
const CLEAR_OF_HANDLE: f64 = 0.1;
/// The gripper's Euler angles (degrees) every policy servos to: pointing down.
const HAND_DOWN: [f64; 3] = [90.0, 0.0, 0.0];

/// What the expert reads from an observation.
struct View {
    ee: Vector,
    ee_deg: [f64; 3],
    open: bool,
    handle: Vector,
    /// The drawer's opened fraction.
    opening: f64,
}

impl View {
    fn of(obs: &[f32]) -> Self {
        let v = |k: usize| Vector::new(obs[k] as f64, obs[k + 1] as f64, obs[k + 2] as f64);
        let q = Rotation::from_xyzw(obs[OBS_EE + 3] as f64, obs[OBS_EE + 4] as f64, obs[OBS_EE + 5] as f64, obs[OBS_EE + 6] as f64);
        View {
            ee: v(OBS_EE),
            ee_deg: euler_deg(q.normalize()),
            open: obs[OBS_GRIPPER_OPEN] > 0.5,
            handle: v(OBS_HANDLE),
            opening: drawer_opening(obs),
        }
    }

    fn object(obs: &[f32], i: usize) -> Vector {
        Vector::new(obs[7 * i] as f64, obs[7 * i + 1] as f64, obs[7 * i + 2] as f64)
    }

    fn angles(&self, gain: f64) -> [f64; 3] {
        std::array::from_fn(|k| (HAND_DOWN[k] - self.ee_deg[k]) * gain)
    }
}

/// One sub-policy's state.
#[derive(Debug, Clone, PartialEq)]
enum Policy {
    /// `PickPlaceTarget2`: above the object at the current height, down to the pick point, close, lift
    /// toward the start pose until the object is above `lift_height`, to the drop point, open.
    PickPlace { object: usize, pick: Vector, drop: Vector, lift_height: f64, place_attempted: bool },
    /// `DrawerOpen`: above the handle, down to it, push +x until open, up.
    DrawerOpen,
    /// `DrawerClose2`: to a point beyond and above the handle, push toward the drawer until closed, back.
    DrawerClose { pushing: bool, closing: bool },
}

/// The expert of one episode: its sub-policies in order, each done or not.
pub struct OfficeExpert {
    world: Arc<OfficeWorld>,
    policies: Vec<(Policy, bool)>,
    ee_init: Vector,
    /// The script ran out (or met a state its original raises on) before the env ended the episode.
    ran_out: bool,
}

impl OfficeExpert {
    pub fn new(world: Arc<OfficeWorld>) -> Self {
        OfficeExpert { world, policies: Vec::new(), ee_init: Vector::ZERO, ran_out: false }
    }

    /// One sub-policy's action; `None` where the original raises (the drawer already closed before a
    /// close began).
    fn policy_action(policy: &mut Policy, done: &mut bool, obs: &[f32], v: &View, ee_init: Vector) -> Option<[f64; 7]> {
        let act = |xyz: Vector, angles: [f64; 3], grip: f64| Some([xyz.x, xyz.y, xyz.z, angles[0], angles[1], angles[2], grip]);
        match policy {
            Policy::PickPlace { object, pick, drop, lift_height, place_attempted } => {
                let lifted = View::object(obs, *object).z > *lift_height;
                let to_pick = *pick - v.ee;
                let to_drop = *drop - v.ee;
                if *place_attempted {
                    // The original commands `dz · gain` toward the drop height here, which a lag-free
                    // kinematic arm resting at that height holds at zero for ever (PyBullet's arm sags
                    // off it); ours lifts until 1 cm off it, as the original's comment says it should.
                    if to_drop.z.abs() < 0.01 {
                        return act(Vector::new(0.0, 0.0, 0.5), v.angles(ANGLE_GAIN), 0.0);
                    }
                    *done = true;
                    act(Vector::ZERO, [0.0; 3], 0.0)
                } else if to_pick.length() > 0.02 && v.open {
                    let (mut diff, mut gain, mut angle_gain) = (to_pick, XYZ_GAIN, ANGLE_GAIN);
                    if diff.truncate().length() > 0.02 {
                        diff.z = 0.0;
                    } else {
                        (gain, angle_gain) = (XYZ_GAIN + 0.5, ANGLE_GAIN + 0.1);
                    }
                    act(diff * gain, v.angles(angle_gain), 0.0)
                } else if v.open {
                    act(to_pick * XYZ_GAIN, v.angles(ANGLE_GAIN), -0.9)
                } else if !lifted {
                    act((ee_init - v.ee) * XYZ_GAIN, v.angles(ANGLE_GAIN), 0.0)
                } else if to_drop.truncate().length() > 0.02 {
                    act(to_drop * XYZ_GAIN, v.angles(ANGLE_GAIN), 0.0)
                } else {
                    *place_attempted = true;
                    act(Vector::ZERO, [0.0; 3], 0.9)
                }
            }
            Policy::DrawerOpen => {
                let handle = v.handle + Vector::new(0.01, 0.0, 0.0);
                let open = v.opening > DRAWER_OPENED;
                if (handle - v.ee).truncate().length() > 0.03 && !open {
                    let d = (handle - v.ee) * XYZ_GAIN;
                    act(Vector::new(d.x, d.y, 0.0), v.angles(DRAWER_ANGLE_GAIN), 0.0)
                } else if (handle - v.ee).length() > 0.06 && !open {
                    act((handle - v.ee) * XYZ_GAIN, v.angles(DRAWER_ANGLE_GAIN), 0.0)
                } else if !open {
                    act(Vector::X, [0.0; 3], 0.0)
                } else if v.ee.z > -0.2 {
                    *done = true;
                    act(Vector::ZERO, [0.0; 3], 0.0)
                } else {
                    act(Vector::new(0.0, 0.0, 0.7), v.angles(DRAWER_ANGLE_GAIN), 0.0)
                }
            }
            Policy::DrawerClose { pushing, closing } => {
                let closed = v.opening < DRAWER_CLOSED_BELOW;
                let drawer = v.handle - Vector::new(HANDLE_OFFSET[0], HANDLE_OFFSET[1], HANDLE_OFFSET[2]);
                let push_from = v.handle + Vector::new(0.1, 0.0, 0.12);
                let ready = v.ee.x > push_from.x - 0.05 && (v.ee.y - push_from.y).abs() < 0.1 && v.ee.z < push_from.z + 0.05;
                if closed && !*closing {
                    return None;
                }
                if closed {
                    if (v.ee - ee_init).length() < 0.2 {
                        *done = true;
                        return act(Vector::ZERO, [0.0; 3], 0.0);
                    }
                    // Not in the original: straight up clear of the handle first. Its straight way
                    // back dragged the handle with the open fingers and opened the drawer again in a
                    // third of our episodes (PyBullet's fingers slip off the handle's mesh).
                    if v.ee.z < v.handle.z + CLEAR_OF_HANDLE {
                        return act(Vector::new(0.0, 0.0, 0.7), [0.0; 3], 0.0);
                    }
                    return act((ee_init - v.ee) * XYZ_GAIN, [0.0; 3], 0.0);
                }
                if !*pushing && !ready {
                    act((push_from - v.ee) * XYZ_GAIN, [0.0; 3], -0.7)
                } else {
                    (*pushing, *closing) = (true, true);
                    act((drawer - v.ee) * 3.0, [0.0; 3], 0.7)
                }
            }
        }
    }
}

impl Expert for OfficeExpert {
    fn begin(&mut self, set: TaskSet, task: usize, obs: &[f32], rng: &mut SislRng) -> Result<(), EnvError> {
        let task = self.world.task(set, task)?;
        let view = View::of(obs);
        self.ee_init = view.ee;
        self.ran_out = false;
        let lift = Normal::new(-0.31, 0.01).expect("a valid normal");
        self.policies.clear();
        for (object, organiser) in task.pairs {
            let mut pick = View::object(obs, object);
            pick.z = -0.34;
            if object == 1 {
                pick.x += 0.01; // roboverse's offset for `shed` (not `shed_2`)
            }
            let t = target_point(organiser);
            let drop = Vector::new(t[0], t[1], -0.15);
            let pick_place = Policy::PickPlace { object, pick, drop, lift_height: lift.sample(rng), place_attempted: false };
            if organiser == Organiser::Drawer {
                self.policies.push((Policy::DrawerOpen, false));
                self.policies.push((pick_place, false));
                self.policies.push((Policy::DrawerClose { pushing: false, closing: false }, false));
            } else {
                self.policies.push((pick_place, false));
            }
        }
        Ok(())
    }

    fn act(&mut self, obs: &[f32], out: &mut [f32]) {
        out.fill(0.0);
        if self.ran_out {
            return;
        }
        let view = View::of(obs);
        let ee_init = self.ee_init;
        let action =
            self.policies.iter_mut().find(|(_, done)| !done).map(|(policy, done)| Self::policy_action(policy, done, obs, &view, ee_init));
        match action {
            Some(Some(a)) => {
                for (o, v) in out.iter_mut().zip(a) {
                    *o = v.clamp(-1.0, 1.0) as f32;
                }
            }
            _ => self.ran_out = true,
        }
    }

    fn discard_episode(&self) -> bool {
        self.ran_out && self.world.config.recollect_unfinished
    }
}

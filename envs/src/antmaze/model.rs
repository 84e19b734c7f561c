//! The D4RL ant as MuJoCo compiled it, read from the JSON `scripts/export_ant_model.py` writes, and checked for the shape sisl's body needs.

use std::path::Path;

use serde::Deserialize;

use crate::EnvError;
pub use crate::mujoco_model::{ModelBody, ModelGeom, ModelJoint};

/// A torque motor on one joint.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelActuator {
    pub name: String,
    /// Index into `joints`.
    pub joint: usize,
    pub gear: f64,
    pub ctrlrange: [f64; 2],
}

/// The whole exported model.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AntModel {
    pub source: String,
    pub timestep: f64,
    pub integrator: String,
    pub gravity: [f64; 3],
    pub frame_skip: usize,
    pub qpos0: Vec<f64>,
    pub bodies: Vec<ModelBody>,
    pub geoms: Vec<ModelGeom>,
    pub joints: Vec<ModelJoint>,
    pub actuators: Vec<ModelActuator>,
}

/// Generalised coordinates of the ant: 7 for the free root, one per hinge.
pub const NQ: usize = 15;
/// Generalised velocities: 6 for the free root, one per hinge.
pub const NV: usize = 14;
/// Hinges (4 hips, 4 ankles) and motors.
pub const NU: usize = 8;

impl AntModel {
    /// Reads and checks a model file: one free root on body 0, eight limited hinges after it in
    /// qpos order, one motor per hinge, every body reachable from the torso.
    pub fn load(path: &Path) -> Result<Self, EnvError> {
        crate::mujoco_model::load_checked(path, Self::check)
    }

    fn check(&self) -> Result<(), String> {
        if self.qpos0.len() != NQ {
            return Err(format!("qpos0 has {} entries, the ant has {NQ}", self.qpos0.len()));
        }
        if !(self.timestep > 0.0 && self.frame_skip > 0) {
            return Err("timestep and frame_skip must be positive".into());
        }
        let nb = self.bodies.len() as i64;
        for (i, b) in self.bodies.iter().enumerate() {
            if b.parent >= i as i64 || b.parent < -1 || (i > 0 && b.parent < 0) {
                return Err(format!(
                    "body {i} '{}' has parent {}: bodies must follow their parent and only the torso hangs from the world",
                    b.name, b.parent
                ));
            }
            if !(b.mass > 0.0 && b.inertia.iter().all(|v| *v > 0.0)) {
                return Err(format!("body {i} '{}' has no positive mass and inertia", b.name));
            }
        }
        let root = self.joints.first().ok_or("no joints")?;
        if root.kind != "free" || root.body != 0 || root.qpos_adr != 0 || root.dof_adr != 0 {
            return Err("joint 0 must be the torso's free joint at qpos 0".into());
        }
        let hinges = &self.joints[1..];
        if hinges.len() != NU {
            return Err(format!("{} hinges, the ant has {NU}", hinges.len()));
        }
        for (k, j) in hinges.iter().enumerate() {
            if j.kind != "hinge" || j.qpos_adr != 7 + k || j.dof_adr != 6 + k || j.body < 1 || j.body >= nb {
                return Err(format!("joint '{}' must be hinge {k} at qpos {} on a body below the torso", j.name, 7 + k));
            }
            if hinges[..k].iter().any(|o| o.body == j.body) {
                return Err(format!("body {} carries two hinges", j.body));
            }
            if !(j.limited && j.range[0] < j.range[1]) {
                return Err(format!("hinge '{}' needs a limited range", j.name));
            }
        }
        if self.actuators.len() != NU {
            return Err(format!("{} actuators, the ant has {NU}", self.actuators.len()));
        }
        for a in &self.actuators {
            if a.joint == 0 || a.joint > NU || a.ctrlrange[0].partial_cmp(&a.ctrlrange[1]) != Some(std::cmp::Ordering::Less) {
                return Err(format!("actuator '{}' must drive a hinge within a ctrlrange", a.name));
            }
        }
        for g in &self.geoms {
            if g.body >= nb || !matches!(g.kind.as_str(), "plane" | "sphere" | "capsule") {
                return Err(format!("geom '{}': unsupported type '{}' or body {}", g.name, g.kind, g.body));
            }
        }
        Ok(())
    }

    /// The hinge (index into `joints`) a body carries, if any.
    pub fn hinge_of(&self, body: usize) -> Option<usize> {
        self.joints.iter().position(|j| j.kind == "hinge" && j.body == body as i64)
    }
}

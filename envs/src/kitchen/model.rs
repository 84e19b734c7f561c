//! The D4RL Franka Kitchen as MuJoCo compiled it, read from the JSON `scripts/export_kitchen_model.py` writes, and checked for the layout the 60-D observation and the 9-D action rest on.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

use crate::EnvError;
pub use crate::mujoco_model::{ModelBody, ModelGeom, ModelJoint};

/// MuJoCo's `position` actuator on one joint: `clip(kp·(ctrl − q), forcerange)`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelServo {
    pub name: String,
    /// Index into `joints`.
    pub joint: usize,
    pub kp: f64,
    /// MuJoCo's `biasprm[0..3]`: (0, −kp, 0) for a position servo.
    pub bias: [f64; 3],
    pub forcerange: [f64; 2],
    pub ctrlrange: [f64; 2],
}

/// A joint equality `q[joint] = Σ_k polycoef[k] · q[follows]^k` (MuJoCo's `mjEQ_JOINT`, references 0).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelCoupling {
    pub joint: usize,
    pub follows: usize,
    pub polycoef: [f64; 5],
    pub solref: [f64; 2],
    pub solimp: [f64; 5],
}

/// A named point of a body (a handle, the end effector).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSite {
    pub name: String,
    pub body: i64,
    pub pos: [f64; 3],
    pub quat: [f64; 4],
}

/// A subtask: the observation entries it is judged on and their values when it is done (D4RL's
/// `OBS_ELEMENT_INDICES`, `OBS_ELEMENT_GOALS`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSubtask {
    pub name: String,
    pub indices: Vec<usize>,
    pub goal: Vec<f64>,
}

/// The whole exported kitchen.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KitchenModel {
    pub source: String,
    pub timestep: f64,
    pub frame_skip: usize,
    pub integrator: String,
    pub solver_iterations: usize,
    pub gravity: [f64; 3],
    pub nq: usize,
    pub nv: usize,
    pub robot_dofs: usize,
    pub object_dofs: usize,
    /// The env's reset state (`KitchenV0.init_qpos`); velocities start at 0.
    pub init_qpos: Vec<f64>,
    /// Per observation entry of `qpos[..30]`: the amplitude of its uniform noise.
    pub obs_noise_amplitude: Vec<f64>,
    /// The bounds a servo target is clipped to (`pos_bound` of the robot's DoFs).
    pub servo_target_bounds: Vec<[f64; 2]>,
    /// The seven subtasks, and the distance under which one counts as done (`BONUS_THRESH`).
    pub subtasks: Vec<ModelSubtask>,
    pub completion_threshold: f64,
    pub bodies: Vec<ModelBody>,
    pub joints: Vec<ModelJoint>,
    pub couplings: Vec<ModelCoupling>,
    pub actuators: Vec<ModelServo>,
    pub geoms: Vec<ModelGeom>,
    /// Collision meshes by name: the vertices of their convex hulls, in the mesh frame.
    pub meshes: BTreeMap<String, Vec<[f64; 3]>>,
    pub sites: Vec<ModelSite>,
}

/// Robot DoFs: 7 arm hinges, 2 finger slides (observation 0–8, action 0–8).
pub const ROBOT_DOFS: usize = 9;
/// Object coordinates in the observation (9–29): 14 hinge/slide DoFs and the kettle's 7.
pub const OBJECT_DOFS: usize = 21;
/// The handle (MuJoCo's site) each subtask's object is worked by, by subtask name.
pub const HANDLE_SITES: [(&str, &str); 7] = [
    ("bottom burner", "knob2_site"),
    ("top burner", "knob4_site"),
    ("light switch", "light_site"),
    ("slide cabinet", "slide_site"),
    ("hinge cabinet", "hinge_site2"),
    ("microwave", "microhandle_site"),
    ("kettle", "kettle_site"),
];

impl KitchenModel {
    /// Reads and checks a model file.
    pub fn load(path: &Path) -> Result<Self, EnvError> {
        crate::mujoco_model::load_checked(path, Self::check)
    }

    /// The joint named `name`.
    pub fn joint(&self, name: &str) -> Option<(usize, &ModelJoint)> {
        self.joints.iter().enumerate().find(|(_, j)| j.name == name)
    }

    /// The subtask named `name`, by index.
    pub fn subtask(&self, name: &str) -> Option<usize> {
        self.subtasks.iter().position(|t| t.name == name)
    }

    /// The site named `name`.
    pub fn site(&self, name: &str) -> Option<&ModelSite> {
        self.sites.iter().find(|s| s.name == name)
    }

    fn check(&self) -> Result<(), String> {
        if (self.robot_dofs, self.object_dofs) != (ROBOT_DOFS, OBJECT_DOFS) || self.nq != ROBOT_DOFS + OBJECT_DOFS {
            return Err(format!(
                "{} robot and {} object coordinates in qpos of {}: the kitchen has 9, 21 and 30",
                self.robot_dofs, self.object_dofs, self.nq
            ));
        }
        if !(self.timestep > 0.0 && self.frame_skip > 0) {
            return Err("timestep and frame_skip must be positive".into());
        }
        let lens = [
            ("init_qpos", self.init_qpos.len(), self.nq),
            ("obs_noise_amplitude", self.obs_noise_amplitude.len(), self.nq),
            ("servo_target_bounds", self.servo_target_bounds.len(), ROBOT_DOFS),
        ];
        for (what, got, want) in lens {
            if got != want {
                return Err(format!("{what} has {got} entries, not {want}"));
            }
        }
        let nb = self.bodies.len() as i64;
        for (i, b) in self.bodies.iter().enumerate() {
            if b.parent >= i as i64 || b.parent < -1 {
                return Err(format!("body {i} '{}' has parent {}: bodies must follow their parent", b.name, b.parent));
            }
        }
        // qpos and qvel are the joints in order: each joint's coordinates follow the last one's.
        let (mut q, mut v) = (0, 0);
        for j in &self.joints {
            let (nq, nv) = match j.kind.as_str() {
                "hinge" | "slide" => (1, 1),
                "free" => (7, 6),
                other => return Err(format!("joint '{}' has type '{other}'; the kitchen has hinges, slides and one free joint", j.name)),
            };
            if j.qpos_adr != q || j.dof_adr != v || j.body < 0 || j.body >= nb {
                return Err(format!("joint '{}' must start at qpos {q}, dof {v} on a body of the model", j.name));
            }
            if j.kind != "free" && !(j.limited && j.range[0] < j.range[1]) {
                return Err(format!("joint '{}' needs a limited range", j.name));
            }
            (q, v) = (q + nq, v + nv);
        }
        if (q, v) != (self.nq, self.nv) {
            return Err(format!("the joints hold {q} coordinates and {v} DoFs, the model says {} and {}", self.nq, self.nv));
        }
        if self.actuators.len() != ROBOT_DOFS || self.actuators.iter().enumerate().any(|(k, a)| a.joint != k) {
            return Err("one position servo per robot DoF, in order".into());
        }
        for a in &self.actuators {
            if !(a.kp > 0.0 && a.forcerange[0] < a.forcerange[1] && a.ctrlrange[0] < a.ctrlrange[1]) {
                return Err(format!("servo '{}' needs kp > 0 and ordered force and control ranges", a.name));
            }
        }
        for c in &self.couplings {
            let hinge_or_slide = |k: usize| self.joints.get(k).is_some_and(|j| j.kind != "free");
            if !(hinge_or_slide(c.joint) && hinge_or_slide(c.follows)) || c.polycoef[1] == 0.0 {
                return Err(format!("coupling of joint {} to joint {} must link two hinges or slides linearly", c.joint, c.follows));
            }
        }
        for g in &self.geoms {
            let known = matches!(g.kind.as_str(), "plane" | "sphere" | "capsule" | "cylinder" | "box" | "ellipsoid" | "mesh");
            if g.body >= nb || g.body < -1 || !known {
                return Err(format!("geom '{}': unsupported type '{}' or body {}", g.name, g.kind, g.body));
            }
            if g.kind == "mesh" && g.mesh.as_ref().is_none_or(|m| self.meshes.get(m).is_none_or(|v| v.len() < 4)) {
                return Err(format!("geom '{}' names no mesh of four or more hull vertices", g.name));
            }
        }
        for (k, t) in self.subtasks.iter().enumerate() {
            if t.indices.is_empty() || t.indices.len() != t.goal.len() || t.indices.iter().any(|&i| i >= self.nq) {
                return Err(format!("subtask '{}' needs as many goal values as observation entries, each below {}", t.name, self.nq));
            }
            if self.subtasks[..k].iter().any(|o| o.name == t.name) {
                return Err(format!("subtask '{}' is listed twice", t.name));
            }
        }
        if !self.completion_threshold.is_finite() || self.completion_threshold <= 0.0 {
            return Err("completion_threshold must be positive".into());
        }
        if self.sites.iter().any(|s| s.body < -1 || s.body >= nb) {
            return Err("a site on a body outside the model".into());
        }
        Ok(())
    }
}

//! MuJoCo's compiled model as the export scripts write it (`scripts/export_*_model.py`): bodies in their parent's frame, joints and collision geoms, shared by the worlds built from a MuJoCo model.

use std::path::Path;

use serde::Deserialize;
use serde::de::DeserializeOwned;

use crate::EnvError;

/// Reads an exported model file and checks it with `check` (its message becomes the error's).
pub fn load_checked<M: DeserializeOwned>(path: &Path, check: impl FnOnce(&M) -> Result<(), String>) -> Result<M, EnvError> {
    let text = std::fs::read_to_string(path).map_err(|source| EnvError::Read { path: path.into(), source })?;
    let model: M = serde_json::from_str(&text).map_err(|e| EnvError::malformed(path, e.to_string()))?;
    check(&model).map_err(|why| EnvError::malformed(path, why))?;
    Ok(model)
}

/// One body in its parent's frame (MuJoCo's `body_*` arrays); `parent` −1 is the world.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelBody {
    pub name: String,
    pub parent: i64,
    pub pos: [f64; 3],
    /// (w, x, y, z), as MuJoCo writes quaternions.
    pub quat: [f64; 4],
    pub mass: f64,
    /// Centre of mass and principal inertia frame in the body frame.
    pub ipos: [f64; 3],
    pub iquat: [f64; 4],
    /// Principal moments of inertia.
    pub inertia: [f64; 3],
    /// A mocap body (moved by the env, not simulated); absent in the ant's export.
    #[serde(default)]
    pub mocap: bool,
}

/// A collision shape in its body's frame.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelGeom {
    pub name: String,
    pub body: i64,
    /// `plane`, `sphere` (size[0] = radius), `capsule` and `cylinder` (radius, half-length along the
    /// local z), `box` (half-sizes), `ellipsoid` (semi-axes) or `mesh` (its convex hull, by name).
    #[serde(rename = "type")]
    pub kind: String,
    pub size: [f64; 3],
    pub pos: [f64; 3],
    pub quat: [f64; 4],
    pub contype: u32,
    pub conaffinity: u32,
    /// Contact dimensionality (3: sliding friction; 4 adds torsional, 6 rolling); the ant's export omits it.
    #[serde(default = "three")]
    pub condim: u32,
    pub friction: [f64; 3],
    pub margin: f64,
    pub solref: [f64; 2],
    pub solimp: [f64; 5],
    /// The mesh of a `mesh` geom.
    #[serde(default)]
    pub mesh: Option<String>,
}

fn three() -> u32 {
    3
}

/// A joint of a body: `free`, `hinge` or `slide`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelJoint {
    pub name: String,
    pub body: i64,
    #[serde(rename = "type")]
    pub kind: String,
    pub qpos_adr: usize,
    pub dof_adr: usize,
    /// Anchor and axis in the body frame.
    pub pos: [f64; 3],
    pub axis: [f64; 3],
    pub limited: bool,
    /// Radians (hinge) or metres (slide).
    pub range: [f64; 2],
    pub armature: f64,
    pub damping: f64,
    /// Dry friction of the DoF (N·m or N); the ant's export omits it (0).
    #[serde(default)]
    pub frictionloss: f64,
    /// A spring toward `springref`; the ant's export omits both (0).
    #[serde(default)]
    pub stiffness: f64,
    #[serde(default)]
    pub springref: f64,
    pub solref: [f64; 2],
    pub solimp: [f64; 5],
    pub margin: f64,
}

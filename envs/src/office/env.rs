//! The Office env: SISL's `MTOfficeEnv` on sisl's physics — the 76-D observation, the 8-D end-effector action through IK, the discrete gripper, +1 per subtask in order, 300 steps.

use std::path::Path;
use std::sync::Arc;

use rand::RngExt;
use rapier3d_f64::prelude::*;
use sisl_core::rng::{SislRng, seeded};

use super::arm::{euler_deg, from_euler_deg};
use super::config::OfficeConfig;
use super::physics::OfficeSim;
use super::scene::*;
use super::tasks::{OfficeTask, OfficeTasks, Subtask};
use crate::env::clip_action;
use crate::grid::tasks::TaskFiles;
use crate::{Env, EnvError, EnvSpec, Step, TaskSet};

/// Observation: 7 objects × (position, quaternion x y z w), the drawer handle, the end effector's
/// position and quaternion, the two finger slides, the gripper-open flag, the monitor's and lamp's poses.
pub const OBS_DIM: usize = 76;
/// Action: end-effector translation (3, × 0.2 m), rotation (3, × 20° of Euler angles), gripper
/// (> 0.5 opens, < −0.5 closes), and a "neutral" entry the env ignores.
pub const ACT_DIM: usize = 8;
/// Where the observation's parts start.
pub const OBS_HANDLE: usize = 49;
pub const OBS_EE: usize = 52;
pub const OBS_FINGERS: usize = 59;
pub const OBS_GRIPPER_OPEN: usize = 61;
pub const OBS_DESK: usize = 62;
/// End-effector translation per unit action (m) and Euler-angle change per unit action (degrees).
pub const XYZ_SCALE: f64 = 0.2;
pub const ANGLE_SCALE: f64 = 20.0;

/// A loaded office, shared by the envs made from it.
#[derive(Debug, Clone)]
pub struct OfficeWorld {
    pub config: OfficeConfig,
    pub tasks: OfficeTasks,
    pub spec: EnvSpec,
}

impl OfficeWorld {
    /// Validates the settings and loads the task lists, relative to `base_dir`.
    pub fn load(config: &OfficeConfig, base_dir: &Path) -> Result<Arc<Self>, EnvError> {
        config.validate()?;
        let files = TaskFiles { train: &config.train_tasks, test: &config.test_tasks, offline: &config.offline_tasks };
        let tasks = OfficeTasks::load(base_dir, &files)?;
        // Positions inside the room, unit quaternions, the finger slides, the flag; the desk objects exact.
        let (mut low, mut high) = (vec![-1.0f32; OBS_DIM], vec![1.0f32; OBS_DIM]);
        for k in (0..7).map(|i| 7 * i).chain([OBS_HANDLE, OBS_EE]) {
            low[k..k + 3].copy_from_slice(&[-1.0, -1.0, -1.0]);
            high[k..k + 3].copy_from_slice(&[2.0, 2.0, 1.0]);
        }
        (low[OBS_FINGERS], high[OBS_FINGERS]) = (0.0, 0.04);
        (low[OBS_FINGERS + 1], high[OBS_FINGERS + 1]) = (-0.04, 0.0);
        (low[OBS_GRIPPER_OPEN], high[OBS_GRIPPER_OPEN]) = (0.0, 1.0);
        for (k, pose) in DESK_OBJECTS.iter().enumerate() {
            for (j, v) in pose.iter().enumerate() {
                (low[OBS_DESK + 7 * k + j], high[OBS_DESK + 7 * k + j]) = (*v as f32, *v as f32);
            }
        }
        let spec = EnvSpec {
            obs_dim: OBS_DIM,
            act_dim: ACT_DIM,
            obs_low: low,
            obs_high: high,
            act_low: vec![-1.0; ACT_DIM],
            act_high: vec![1.0; ACT_DIM],
            max_steps: config.max_steps,
        };
        Ok(Arc::new(OfficeWorld { config: config.clone(), tasks, spec }))
    }

    /// Task `index` of `set`.
    pub fn task(&self, set: TaskSet, index: usize) -> Result<OfficeTask, EnvError> {
        self.tasks.task(set, index)
    }
}

/// The seven objects' start positions: each spawn area's points drawn uniformly at least the spacing
/// apart (rejection, as roboverse's `generate_*_object_positions`), then shuffled over the objects.
pub fn spawn_positions(rng: &mut SislRng) -> [[f64; 2]; 7] {
    let mut points = Vec::with_capacity(7);
    for (lo, hi, count) in SPAWN_AREAS {
        let start = points.len();
        for _ in 0..count {
            let mut p = [0.0; 2];
            for _ in 0..1000 {
                p = [rng.random_range(lo[0]..hi[0]), rng.random_range(lo[1]..hi[1])];
                let apart = |q: &[f64; 2]| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt() >= SPAWN_SPACING;
                if points[start..].iter().all(apart) {
                    break;
                }
            }
            points.push(p);
        }
    }
    for i in (1..points.len()).rev() {
        points.swap(i, rng.random_range(0..=i));
    }
    std::array::from_fn(|i| points[i])
}

/// Whether `subtask` is done in observation `obs` (roboverse's `check_grasp`, `check_in_container`,
/// the drawer's opened fraction; every quantity they read is in the observation).
pub fn subtask_done(obs: &[f32], subtask: Subtask) -> bool {
    let at = |k: usize| Vector::new(obs[k] as f64, obs[k + 1] as f64, obs[k + 2] as f64);
    match subtask {
        Subtask::Pick(i) => {
            let p = at(7 * i);
            p.z > PICK_HEIGHT && (p - at(OBS_EE)).length() < PICK_RADIUS
        }
        Subtask::Place(i, organiser) => {
            let p = at(7 * i);
            let t = target_point(organiser);
            p.z < PLACE_HEIGHT && ((p.x - t[0]).powi(2) + (p.y - t[1]).powi(2)).sqrt() < PLACE_RADIUS
        }
        Subtask::DrawerOpen => drawer_opening(obs) > DRAWER_OPENED,
        Subtask::DrawerClosed => drawer_opening(obs) < DRAWER_CLOSED_BELOW,
    }
}

/// The drawer's opened fraction in an observation, from its handle's x.
pub fn drawer_opening(obs: &[f32]) -> f64 {
    (obs[OBS_HANDLE] as f64 - HANDLE_OFFSET[0] - DRAWER_CLOSED[0]) / DRAWER_TRAVEL
}

/// How many of `task`'s subtasks are credited after each observation of an episode, by the env's
/// rule (one per step, in order): what a picture of a recorded episode shows.
pub fn credited_along(task: &OfficeTask, observations: &[&[f32]]) -> Vec<usize> {
    let subtasks = task.subtasks();
    let mut done = 0;
    observations
        .iter()
        .enumerate()
        .map(|(t, obs)| {
            if t > 0 && done < subtasks.len() && subtask_done(obs, subtasks[done]) {
                done += 1;
            }
            done
        })
        .collect()
}

/// One office episode at a time.
pub struct Office {
    world: Arc<OfficeWorld>,
    sim: OfficeSim,
    remaining: Vec<Subtask>,
    obs: [f32; OBS_DIM],
    steps: usize,
}

impl Office {
    pub fn new(world: Arc<OfficeWorld>) -> Self {
        let sim = OfficeSim::new(&spawn_positions(&mut seeded(0, 0x0ff1)));
        let remaining = world.tasks.train[0].subtasks();
        let mut env = Office { world, sim, remaining, obs: [0.0; OBS_DIM], steps: 0 };
        env.observe();
        env
    }

    /// The physics, for pictures and checks.
    pub fn sim(&self) -> &OfficeSim {
        &self.sim
    }

    /// The subtasks of the episode's task not rewarded yet, in order.
    pub fn remaining(&self) -> &[Subtask] {
        &self.remaining
    }

    fn observe(&mut self) {
        let put = |obs: &mut [f32; OBS_DIM], at: usize, p: Vector, q: Option<Rotation>| {
            for k in 0..3 {
                obs[at + k] = p[k] as f32;
            }
            if let Some(q) = q {
                // q and −q are the same rotation: reported with w ≥ 0.
                let q = if q.w < 0.0 { -q } else { q };
                obs[at + 3..at + 7].copy_from_slice(&[q.x as f32, q.y as f32, q.z as f32, q.w as f32]);
            }
        };
        for i in 0..7 {
            let pose = self.sim.object(i);
            put(&mut self.obs, 7 * i, pose.translation, Some(pose.rotation));
        }
        put(&mut self.obs, OBS_HANDLE, self.sim.handle_position(), None);
        let ee = self.sim.end_effector();
        put(&mut self.obs, OBS_EE, ee.translation, Some(ee.rotation));
        let f = self.sim.finger();
        self.obs[OBS_FINGERS] = f as f32;
        self.obs[OBS_FINGERS + 1] = -f as f32;
        self.obs[OBS_GRIPPER_OPEN] = if self.sim.gripper_open() { 1.0 } else { 0.0 };
        for (k, pose) in DESK_OBJECTS.iter().enumerate() {
            for (j, v) in pose.iter().enumerate() {
                self.obs[OBS_DESK + 7 * k + j] = *v as f32;
            }
        }
    }
}

impl Env for Office {
    fn spec(&self) -> &EnvSpec {
        &self.world.spec
    }

    fn num_tasks(&self, set: TaskSet) -> usize {
        self.world.tasks.get(set).len()
    }

    /// The arm at its reset pose, the gripper open, the drawer closed; `seed` draws where the objects start.
    fn reset(&mut self, set: TaskSet, task: usize, seed: u64) -> Result<(), EnvError> {
        let task = self.world.task(set, task)?;
        self.sim = OfficeSim::new(&spawn_positions(&mut seeded(seed, 0x0ff1)));
        self.remaining = task.subtasks();
        self.steps = 0;
        self.observe();
        Ok(())
    }

    /// The end effector's target is its pose moved by the action (clipped to the workspace box), solved
    /// by IK and tracked by the joints; the gripper opens or closes past ±0.5 in a longer step; then the
    /// current subtask, if done, pays +1 and the next one becomes current.
    fn step(&mut self, action: &[f32]) -> Step {
        let a: [f64; ACT_DIM] = std::array::from_fn(|i| action.get(i).copied().map_or(0.0, clip_action));
        let ee = self.sim.end_effector();
        let target = Vector::new(
            (ee.translation.x + XYZ_SCALE * a[0]).clamp(EE_LOW[0], EE_HIGH[0]),
            (ee.translation.y + XYZ_SCALE * a[1]).clamp(EE_LOW[1], EE_HIGH[1]),
            (ee.translation.z + XYZ_SCALE * a[2]).clamp(EE_LOW[2], EE_HIGH[2]),
        );
        let e = euler_deg(ee.rotation);
        let rotation = from_euler_deg([e[0] + ANGLE_SCALE * a[3], e[1] + ANGLE_SCALE * a[4], e[2] + ANGLE_SCALE * a[5]]);
        let was_open = self.sim.gripper_open();
        let open = if a[6] > 0.5 {
            true
        } else if a[6] < -0.5 {
            false
        } else {
            was_open
        };
        let world = self.world.clone();
        let cfg = &world.config;
        let substeps = if open != was_open { cfg.gripper_substeps } else { cfg.substeps };
        let q = self.sim.arm().solve(self.sim.q(), target, rotation);
        self.sim.step(&q, open, substeps, cfg.tracking_gain, cfg.joint_acceleration);
        self.steps += 1;
        self.observe();
        let reward = match self.remaining.first() {
            Some(&s) if subtask_done(&self.obs, s) => {
                self.remaining.remove(0);
                1.0
            }
            _ => 0.0,
        };
        let terminated = self.remaining.is_empty();
        Step { reward, terminated, truncated: !terminated && self.steps >= cfg.max_steps }
    }

    fn observation(&self) -> &[f32] {
        &self.obs
    }

    fn elapsed_steps(&self) -> usize {
        self.steps
    }

    fn set_from_observation(&mut self, _obs: &[f32]) -> Result<(), EnvError> {
        Err(EnvError::BadObservation("an office observation holds no joint angles or velocities: it is not the simulator's state".into()))
    }
}

//! The `[office]` settings: the task files, the episode limit, the substeps of the arm's position control, the joints' tracking gain and the data collection's re-collection rule.

use serde::{Deserialize, Serialize};

use crate::EnvError;
use crate::error::positive;

/// Office world settings. Defaults are roboverse's `Widow250OfficeEnv` as SISL's `MTOfficeEnv` runs it
/// (WORLDS.md §4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OfficeConfig {
    /// Task lists, CSV `subtask1,subtask2,subtask3` of `object:organiser`, relative to the config file.
    pub train_tasks: String,
    pub test_tasks: String,
    pub offline_tasks: String,
    /// Time limit in env steps.
    pub max_steps: usize,
    /// Physics steps of 1/240 s per env step (roboverse's `num_sim_steps`).
    pub substeps: usize,
    /// Physics steps of the step that opens or closes the gripper (`num_sim_steps_discrete_action`).
    pub gripper_substeps: usize,
    /// The share of its remaining error each joint closes per physics step (PyBullet's position
    /// control `positionGain`, read as that fraction; not calibrated against PyBullet).
    pub tracking_gain: f64,
    /// The most each joint's velocity changes per second (rad/s²), standing for PyBullet's force limit
    /// of 5 on the position motors: 5 over the diagonal of PyBullet's mass matrix of the arm at the reset
    /// pose (`bench/office_vs_pybullet.py` prints it); absent, a joint closes its share of the error at once.
    pub joint_acceleration: Option<[f64; 6]>,
    /// An offline episode in which the scripted expert finishes its plan before the env ends is thrown
    /// away and collected again (SISL's `rollout_office`); counted in the dataset's metadata.
    pub recollect_unfinished: bool,
}

impl Default for OfficeConfig {
    fn default() -> Self {
        OfficeConfig {
            train_tasks: "office/train-tasks.csv".into(),
            test_tasks: "office/test-tasks.csv".into(),
            offline_tasks: "office/offline-tasks.csv".into(),
            max_steps: 300,
            substeps: 10,
            gripper_substeps: 75,
            tracking_gain: 0.03,
            joint_acceleration: Some([309.6, 84.1, 159.8, 2191.0, 2364.7, 36639.4]),
            recollect_unfinished: true,
        }
    }
}

impl OfficeConfig {
    pub fn validate(&self) -> Result<(), EnvError> {
        if self.max_steps == 0 {
            return Err(EnvError::setting("office.max_steps", "must be at least 1"));
        }
        if self.substeps == 0 || self.gripper_substeps == 0 {
            return Err(EnvError::setting("office.substeps", "substeps and gripper_substeps must be at least 1"));
        }
        positive("office.tracking_gain", self.tracking_gain)?;
        for a in self.joint_acceleration.iter().flatten() {
            positive("office.joint_acceleration", *a)?;
        }
        if self.tracking_gain > 1.0 {
            return Err(EnvError::setting("office.tracking_gain", format!("must be at most 1, got {}", self.tracking_gain)));
        }
        Ok(())
    }
}

//! The office-cleaning world of SkiLD and SISL (roboverse's `Widow250OfficeEnv`): the WidowX arm's kinematics, the scene, its physics on rapier, the task lists and their subtasks, the env and the scripted expert.

pub mod arm;
pub mod config;
pub mod env;
pub mod expert;
pub mod object_hulls;
pub mod physics;
pub mod scene;
pub mod tasks;

pub use config::OfficeConfig;
pub use env::{Office, OfficeWorld};
pub use expert::OfficeExpert;
pub use tasks::{OfficeTask, OfficeTasks, Organiser, Subtask};

#[cfg(test)]
mod tests;

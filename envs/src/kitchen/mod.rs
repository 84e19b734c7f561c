//! The Franka Kitchen: MuJoCo's compiled model, read and checked, its physics on rapier (with the grasp assist), the task lists and the ordered credit, the env, the arm's kinematics, the reaching primitives and the scripted oracle.

mod colliders;
pub mod config;
pub mod env;
pub mod kinematics;
pub mod model;
pub mod oracle;
pub mod physics;
pub mod reach;
pub mod tasks;

pub use config::KitchenConfig;
pub use env::{Kitchen, KitchenWorld};
pub use kinematics::ArmKinematics;
pub use model::KitchenModel;
pub use oracle::KitchenOracle;
pub use physics::KitchenSim;
pub use tasks::{KitchenTask, KitchenTasks, OrderedCredit};

#[cfg(test)]
mod arm_tests;
#[cfg(test)]
mod oracle_tests;
#[cfg(test)]
mod tests;

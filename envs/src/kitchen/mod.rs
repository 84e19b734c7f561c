//! The Franka Kitchen (issue #26, under construction): MuJoCo's compiled model, read and checked, its physics on rapier, the task lists and the ordered credit, the env, the arm's kinematics and the reaching primitive; its oracle and its place in the world registry follow.

mod colliders;
pub mod config;
pub mod env;
pub mod kinematics;
pub mod model;
pub mod physics;
pub mod reach;
pub mod tasks;

pub use config::KitchenConfig;
pub use env::{Kitchen, KitchenWorld};
pub use kinematics::ArmKinematics;
pub use model::KitchenModel;
pub use physics::KitchenSim;
pub use tasks::{KitchenTask, KitchenTasks, OrderedCredit};

#[cfg(test)]
mod tests;

//! The Franka Kitchen (issue #26, under construction): MuJoCo's compiled model, read and checked, its physics on rapier, the task lists and the ordered credit; the env follows.

pub mod model;
pub mod physics;
pub mod tasks;

pub use model::KitchenModel;
pub use physics::KitchenSim;
pub use tasks::{KitchenTask, KitchenTasks, OrderedCredit};

#[cfg(test)]
mod tests;

//! The Franka Kitchen (issue #26, under construction): MuJoCo's compiled model, read and checked, and its physics on rapier; the env follows.

pub mod model;
pub mod physics;

pub use model::KitchenModel;
pub use physics::KitchenSim;

#[cfg(test)]
mod tests;

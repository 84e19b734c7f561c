//! The Franka Kitchen (issue #26, under construction): MuJoCo's compiled model, read and checked, and the arm on its servos; the objects and the world follow.

pub mod model;
pub mod physics;

pub use model::KitchenModel;
pub use physics::KitchenSim;

#[cfg(test)]
mod tests;

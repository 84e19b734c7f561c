//! The Franka Kitchen (issue #26, under construction): MuJoCo's compiled model, read and checked; the world follows.

pub mod model;

pub use model::KitchenModel;

#[cfg(test)]
mod tests;

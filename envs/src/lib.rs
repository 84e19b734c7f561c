//! sisl's worlds on rapier3d behind one [`Env`] trait, their scripted oracles, action-noise models and the offline datasets they produce.

pub mod antmaze;
pub mod dataset;
pub mod env;
pub mod error;
pub mod expert;
pub mod grid;
pub mod hinge_chain;
pub mod joint_drive;
pub mod kitchen;
pub mod maze2d;
pub mod mujoco_bodies;
pub mod mujoco_model;
pub mod noise;
pub mod office;
pub mod soft_limit;
pub mod world;

pub use env::{Env, EnvSpec, Goal, Step, TaskLists, TaskSet};
pub use error::EnvError;
pub use noise::{EpisodeNoise, NoiseModel};
pub use world::{LoadedWorld, WORLDS, WorldConfig};

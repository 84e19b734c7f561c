//! The leaf every sisl crate may depend on: seeded random streams, CPU time, files that appear whole or not at all, framed record files (checkpoints, buffers), and SISL's online buffer `B_on`, which the learner and the skill-trainer each keep a copy of.

pub mod atomic_file;
pub mod cpu;
pub mod frames;
pub mod replay;
pub mod rng;

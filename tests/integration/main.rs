//! Integration tests: the real `sisl` binary run on the shipped configs, one test binary for all of them.
#![allow(clippy::unwrap_used)] // a failed unwrap is a failed test (or benchmark)

mod ablations;
mod analyses;
mod antmaze;
mod bad_input;
mod baselines;
mod bridge;
mod dataset;
mod experiment;
mod kitchen;
mod office;
mod resume;
mod rogue;
mod roles;
mod run;
mod skills;
mod support;
mod survival;

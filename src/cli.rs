//! The command-line grammar (clap): every subcommand and flag with its help text.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

/// sisl: Self-Improving Skill Learning, robust skill-based meta-RL as an actor-learner system.
#[derive(Debug, Parser)]
#[command(name = "sisl", version, about, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Collect a reward-free offline dataset from the world's noisy expert into an .npz file.
    Dataset(DatasetArgs),
}

#[derive(Debug, Args)]
pub struct DatasetArgs {
    /// World config, e.g. configs/maze2d.toml.
    pub config: PathBuf,
    /// A dataset preset of the config (expert, 0.5, 1.0, 1.5, inject-0.25, ...); flags below override it.
    #[arg(long)]
    pub preset: Option<String>,
    /// Gaussian action noise σ: a ← clip(a + N(0, σ²), −1, 1).
    #[arg(long, value_name = "SIGMA", allow_negative_numbers = true, conflicts_with = "inject")]
    pub noise: Option<f64>,
    /// Random-action injection: each action is replaced by a uniform one with probability P.
    #[arg(long, value_name = "P", allow_negative_numbers = true)]
    pub inject: Option<f64>,
    /// Number of transitions, split evenly over the offline pairs.
    #[arg(long, value_name = "N")]
    pub transitions: Option<usize>,
    /// Seed; the same seed gives the same bytes.
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    /// Output .npz file (written atomically).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Worker threads (default: all cores); the output does not depend on it.
    #[arg(long, value_name = "T")]
    pub threads: Option<usize>,
}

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
    /// Meta-train and meta-test on a world: skill-trainer, learner and actors as processes over shared memory.
    Run(RunArgs),
    /// Re-run meta-test from a run directory's learner checkpoint.
    MetaTest(MetaTestArgs),
    /// Start one role of a run prepared with `sisl run --prepare-only` (the entry of each docker compose service).
    Role(RoleArgs),
    /// Run a grid of algorithms × datasets × seeds one after another (resumable), then `report` it.
    Experiment(ExperimentArgs),
    /// Write table.md (Table-1 layout, the paper's numbers beside) and curves of an experiment directory.
    Report(ReportArgs),
    /// Collect a reward-free offline dataset from the world's noisy expert into an .npz file.
    Dataset(DatasetArgs),
    /// Train the SPiRL skill model (q, π_l, p) on an offline dataset into a run directory.
    Skills(SkillsArgs),
    /// Subscribe to a run's skill weights and print each version as it arrives (JSON lines).
    SkillsWatch(SkillsWatchArgs),
    /// Draw a skill run: prior rollouts on the maze, held-out reconstructions, learning curves (PNGs in RUN_DIR/plots).
    SkillsPlot(SkillsPlotArgs),
    /// Draw every skill version a SISL run published side by side: π_l under prior skills, and the best B_on trajectories replayed (RUN_DIR/plots/skills_evolution.png).
    SkillsEvolution(SkillsEvolutionArgs),
    /// t-SNE pictures of a run's latents: skills z (q on offline windows per skill version, z ~ π_h as acted) and task latents e (RUN_DIR/plots/tsne_*.png).
    Tsne(TsneArgs),
    /// Draw one episode, of the world's oracle or recorded by a run's final evaluation (the path on the maze; the ant's bodies from the side and above).
    Episode(EpisodeArgs),
}

#[derive(Debug, Args)]
pub struct RunArgs {
    /// Run config, e.g. configs/maze2d-smoke.toml.
    #[arg(required_unless_present = "resume")]
    pub config: Option<PathBuf>,
    /// Continue the interrupted run in RUN_DIR from its learner checkpoint (its own config and
    /// algorithm).
    #[arg(long, value_name = "RUN_DIR", conflicts_with_all = ["config", "algo", "seed", "out", "set", "prepare_only"])]
    pub resume: Option<PathBuf>,
    /// Algorithm (default: run.algo of the config).
    #[arg(long)]
    pub algo: Option<String>,
    /// Actor processes (default: run.actors).
    #[arg(long, value_name = "N")]
    pub actors: Option<usize>,
    /// Seed (default: run.seed).
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    /// Run directory to create (default: runs/{world}__{algo}__{seed}__{time}).
    #[arg(long, value_name = "RUN_DIR")]
    pub out: Option<PathBuf>,
    /// Override a config value, e.g. --set dataset.noise=1.5 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Where datasets and pre-trained skills are cached by their parameters.
    #[arg(long, value_name = "DIR", default_value = "runs/cache")]
    pub cache: PathBuf,
    /// Write one Chrome/Perfetto trace of every role's spans to FILE (open it in ui.perfetto.dev).
    #[arg(long, value_name = "FILE")]
    pub trace: Option<PathBuf>,
    /// Only prepare the run directory (data, skills, config, run id), write its path into FILE and
    /// exit; its roles are then started separately with `sisl role` (docker compose does this).
    #[arg(long, value_name = "FILE", conflicts_with = "trace")]
    pub prepare_only: Option<PathBuf>,
}

/// The roles `sisl role` starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RoleName {
    SkillTrainer,
    Learner,
    Actor,
    /// Carries the run's services to and from another host over zenoh (`--listen` on the
    /// learner's host, `--connect` on an actor host).
    Bridge,
}

#[derive(Debug, Args)]
pub struct RoleArgs {
    /// Which role.
    pub role: RoleName,
    /// The run directory, or a file holding its path (as `sisl run --prepare-only FILE` writes).
    pub run: PathBuf,
    /// Write this role's Chrome/Perfetto trace to FILE (learner and actors; SISL_TRACE=1 in the
    /// environment writes RUN_DIR/traces/ROLE.json).
    #[arg(long, value_name = "FILE")]
    pub trace: Option<PathBuf>,
    /// Actor: take the lowest free id from N up (give each host's actors their own range, e.g. 32 on
    /// a second host, since every actor id of a run must be unique).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub first_id: usize,
    /// Bridge on the learner's host: zenoh endpoints to accept actor hosts on (e.g. tcp/0.0.0.0:7447).
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Bridge on an actor host: the learner host's bridge (e.g. tcp/learner-host:7447).
    #[arg(long, value_name = "ENDPOINT", conflicts_with = "listen")]
    pub connect: Vec<String>,
}

#[derive(Debug, Args)]
pub struct ExperimentArgs {
    /// Run config, e.g. configs/maze2d-small.toml.
    pub config: PathBuf,
    /// A named grid of the config's `studies_file` (temperature, kld_imp, k_iter, components,
    /// dataset_size, injection, diverse, …): its algorithms, datasets, sweeps and overrides, which the
    /// flags below extend or replace.
    #[arg(long, value_name = "NAME")]
    pub study: Option<String>,
    /// Algorithms, comma-separated, of sac, sac-rnd, pearl, pearl-rnd, spirl, simpl, sisl (e.g. simpl,sisl).
    #[arg(long, value_delimiter = ',', required_unless_present = "study")]
    pub algos: Vec<String>,
    /// Datasets, comma-separated: presets of the config (expert, 0.5, medium, inject-0.25, expert-10, …) or noise σs.
    #[arg(long, value_delimiter = ',', required_unless_present = "study")]
    pub datasets: Vec<String>,
    /// Seeds, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "0,1,2")]
    pub seeds: Vec<u64>,
    /// Experiment directory: one run per DATASET/ALGO/seedS; finished runs are kept on a rerun.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Actor processes per run (default: run.actors).
    #[arg(long, value_name = "N")]
    pub actors: Option<usize>,
    /// Override a config value in every run (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Sweep a config key over values (repeatable: a grid over every combination), each cell run as
    /// `DATASET/ALGO@KEY=V/seedS`; `ablation` takes `none` and `+`-joined lists.
    #[arg(long = "sweep", value_name = "KEY=V1,V2,…")]
    pub sweep: Vec<String>,
    /// Where datasets and pre-trained skills are cached by their parameters.
    #[arg(long, value_name = "DIR", default_value = "runs/cache")]
    pub cache: PathBuf,
}

#[derive(Debug, Args)]
pub struct ReportArgs {
    /// Experiment directory written by `sisl experiment`.
    pub dir: PathBuf,
}

#[derive(Debug, Args)]
pub struct MetaTestArgs {
    /// Run directory written by `sisl run`.
    pub run_dir: PathBuf,
    /// Actor processes (default: as the run had).
    #[arg(long, value_name = "N")]
    pub actors: Option<usize>,
}

#[derive(Debug, Args)]
pub struct EpisodeArgs {
    /// World config, e.g. configs/antmaze.toml (an oracle episode; not with --run).
    #[arg(required_unless_present = "run")]
    pub config: Option<PathBuf>,
    /// Draw a recorded episode of a finished run instead: its final policy on a test task, as its
    /// final evaluation recorded it in RUN_DIR/episodes/.
    #[arg(long, value_name = "RUN_DIR", conflicts_with_all = ["config", "tasks", "seed", "noise"])]
    pub run: Option<PathBuf>,
    /// With --run: the evaluation pass, eval_mean (at each skill's mean) or eval (sampled);
    /// default eval_mean where the run has it.
    #[arg(long, requires = "run")]
    pub pass: Option<String>,
    /// Task set: train, test or offline.
    #[arg(long)]
    pub tasks: Option<String>,
    /// Task index in the set.
    #[arg(long, default_value_t = 0)]
    pub task: usize,
    /// Seed of the reset noise, the oracle's jitter and the action noise.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Gaussian action noise σ on the oracle's actions.
    #[arg(long, value_name = "SIGMA", allow_negative_numbers = true)]
    pub noise: Option<f64>,
    /// Frames in the strip.
    #[arg(long, default_value_t = 8)]
    pub frames: usize,
    /// Output PNG (written atomically).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
}

#[derive(Debug, Args)]
pub struct SkillsPlotArgs {
    /// Run directory written by `sisl skills`.
    pub run_dir: PathBuf,
    /// Start cells for the prior rollouts (taken from the offline pairs; the kitchen, whose episodes all
    /// start at the reset pose: groups of rollouts).
    #[arg(long, default_value_t = 6)]
    pub starts: usize,
    /// Rollouts per start cell (per group).
    #[arg(long, default_value_t = 3)]
    pub rollouts: usize,
    /// Skills per rollout.
    #[arg(long, default_value_t = 30)]
    pub skills: usize,
    /// Seed of the prior samples.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

#[derive(Debug, Args)]
pub struct SkillsEvolutionArgs {
    /// Run directory of a finished (or checkpointed) `sisl run` — SISL, whose skill-trainer keeps every version.
    pub run_dir: PathBuf,
    /// Versions drawn, evenly spaced from the first (pre-trained) to the newest.
    #[arg(long, default_value_t = 4)]
    pub versions: usize,
    /// Start cells of the prior rollouts (the kitchen: episodes from the reset pose).
    #[arg(long, default_value_t = 6)]
    pub starts: usize,
    /// Skills per prior rollout.
    #[arg(long, default_value_t = 20)]
    pub skills: usize,
    /// Best `B_on` trajectories replayed (the best of as many training tasks).
    #[arg(long, default_value_t = 4)]
    pub best: usize,
    /// Seed of the prior samples (the same for every version).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

#[derive(Debug, Args)]
pub struct TsneArgs {
    /// Run directory of a finished (or checkpointed) `sisl run` of SiMPL or SISL (SPiRL: skills only).
    pub run_dir: PathBuf,
    /// A second run (e.g. SiMPL beside SISL) whose task latents are drawn beside this run's.
    #[arg(long, value_name = "RUN_DIR")]
    pub compare: Option<PathBuf>,
    /// Points per picture (offline windows, acted skills, task contexts).
    #[arg(long, default_value_t = 600)]
    pub points: usize,
    /// t-SNE perplexity.
    #[arg(long, default_value_t = 30.0)]
    pub perplexity: f64,
    /// Draw each task's contexts from only the newest N transitions of its encoder buffer (default: all,
    /// as the learner does): compares runs whose buffers hold different amounts on equal terms.
    #[arg(long, value_name = "N")]
    pub context_rows: Option<usize>,
    /// t-SNE iterations.
    #[arg(long, default_value_t = 1000)]
    pub iterations: usize,
    /// Seed of the samples and of the embedding.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

#[derive(Debug, Args)]
pub struct SkillsArgs {
    /// Run config, e.g. configs/maze2d.toml (its `[skills]` section).
    pub config: PathBuf,
    /// Offline dataset (.npz from `sisl dataset`).
    #[arg(long, value_name = "FILE")]
    pub dataset: PathBuf,
    /// Run directory to create (metrics.csv, checkpoints/, summary.json).
    #[arg(long, value_name = "RUN_DIR")]
    pub out: PathBuf,
    /// Gradient steps (default: skills.steps of the config).
    #[arg(long, value_name = "N")]
    pub steps: Option<usize>,
    /// Steps between checkpoints (default: skills.checkpoint_every).
    #[arg(long, value_name = "N")]
    pub checkpoint_every: Option<usize>,
    /// Publish the weights over iceoryx2 at every checkpoint, on service sisl/RUN_ID/skills.
    #[arg(long, value_name = "RUN_ID")]
    pub publish: Option<String>,
    /// Override a config value, e.g. --set skills.threads=2 (repeatable; recorded in the run's config.toml).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

#[derive(Debug, Args)]
pub struct SkillsWatchArgs {
    /// Run config whose [skills.model] sizes the weights must have.
    pub config: PathBuf,
    /// Run id the skill-trainer publishes under (`sisl skills --publish RUN_ID`).
    #[arg(long, value_name = "RUN_ID")]
    pub run: String,
    /// Exit after receiving this many versions.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub count: usize,
    /// Give up (exit 1) after this many seconds without all versions.
    #[arg(long, value_name = "SECONDS", default_value_t = 600.0)]
    pub timeout: f64,
    /// Override a config value (repeatable): the same `--set skills.model.…` the trainer was given.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

#[derive(Debug, Args)]
pub struct DatasetArgs {
    /// World config, e.g. configs/maze2d.toml.
    pub config: PathBuf,
    /// A dataset preset of the config (expert, 0.5, 1.0, 1.5, inject-0.25, medium, ...); flags below override it.
    #[arg(long)]
    pub preset: Option<String>,
    /// Gaussian action noise σ: a ← clip(a + N(0, σ²), −1, 1).
    #[arg(long, value_name = "SIGMA", allow_negative_numbers = true, conflicts_with_all = ["inject", "expert_prefix"])]
    pub noise: Option<f64>,
    /// Random-action injection: each action is replaced by a uniform one with probability P.
    #[arg(long, value_name = "P", allow_negative_numbers = true, conflicts_with = "expert_prefix")]
    pub inject: Option<f64>,
    /// Data of diverse quality: the expert with noise σ for the first h steps of each episode, h uniform
    /// in 0..=the episode limit, uniform random actions after.
    #[arg(long, value_name = "SIGMA", allow_negative_numbers = true)]
    pub expert_prefix: Option<f64>,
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

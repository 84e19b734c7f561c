//! `sisl-skill-trainer`: the skill-trainer role as its own process — `train` pre-trains (the same code `sisl skills` runs in-process), `serve` broadcasts trained skills to a run.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use sisl_config::Config;
use sisl_skill_trainer::run::SkillRunError;
use sisl_skill_trainer::{SkillRunOptions, train_skills};

/// The skill-trainer role.
#[derive(Debug, Parser)]
#[command(name = "sisl-skill-trainer", version)]
enum Cli {
    /// Train the SPiRL skill model of CONFIG on an offline dataset.
    Train(Args),
    /// Broadcast the skills of a pre-training run to run RUN_ID until its learner stops.
    Serve(ServeArgs),
}

#[derive(Debug, clap::Args)]
struct ServeArgs {
    /// The run's resolved config.
    config: PathBuf,
    /// Pre-training run directory (from `train` or `sisl skills`).
    #[arg(long)]
    skills: PathBuf,
    #[arg(long)]
    run: String,
    /// Run directory: published.jsonl goes here.
    #[arg(long)]
    out: PathBuf,
    /// SISL: keep refining the skills on DATASET and the run's online trajectories, publishing a
    /// new version whenever the learner asks for a refresh.
    #[arg(long, value_name = "DATASET")]
    refine: Option<PathBuf>,
    /// With --refine: continue the refinement of the interrupted run in --out from its learner
    /// checkpoint and the skill-trainer's refinement checkpoints (`sisl run --resume`).
    #[arg(long, requires = "refine")]
    resume: bool,
}

#[derive(Debug, clap::Args)]
struct Args {
    /// Run config, e.g. configs/maze2d.toml.
    config: PathBuf,
    /// Offline dataset (.npz from `sisl dataset`).
    #[arg(long)]
    dataset: PathBuf,
    /// Run directory to create.
    #[arg(long)]
    out: PathBuf,
    /// Gradient steps (default: skills.steps of the config).
    #[arg(long)]
    steps: Option<usize>,
    /// Steps between checkpoints (default: skills.checkpoint_every).
    #[arg(long)]
    checkpoint_every: Option<usize>,
    /// Publish the weights over iceoryx2 at every checkpoint, on service sisl/RUN_ID/skills.
    #[arg(long, value_name = "RUN_ID")]
    publish: Option<String>,
}

fn main() -> ExitCode {
    sisl_nets::allocator::keep_tensor_memory();
    let args = match sisl_config::cli::parse_or_exit::<Cli>() {
        Ok(a) => a,
        Err(code) => return code,
    };
    let args = match args {
        Cli::Train(a) => a,
        Cli::Serve(a) => return serve(&a),
    };
    let config = match Config::load(&args.config) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let opts = SkillRunOptions {
        steps: args.steps,
        checkpoint_every: args.checkpoint_every,
        progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
        publish: args.publish,
    };
    match train_skills(&config, &args.dataset, &args.out, &opts) {
        Ok(s) => {
            println!(
                "trained {} steps in {:.1} s ({:.0} steps/s): held-out mse {:.5} (best {:.5})",
                s.steps, s.wall_seconds, s.steps_per_second, s.final_holdout_mse, s.best_holdout_mse
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(if matches!(e, SkillRunError::Input(_)) { 2 } else { 1 })
        }
    }
}

fn serve(args: &ServeArgs) -> ExitCode {
    sisl_protocol::shutdown::install();
    let result =
        sisl_config::role::RoleSetup::load(&args.config, &args.run).map_err(anyhow::Error::from).and_then(|r| match &args.refine {
            Some(dataset) => sisl_skill_trainer::refine::refine_skills(&r, &args.skills, dataset, &args.out, args.resume),
            None => sisl_skill_trainer::serve::serve_skills(&r, &args.skills, &args.out),
        });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: skill-trainer: {e:#}");
            ExitCode::FAILURE
        }
    }
}

//! `sisl-skill-trainer`: the skill-trainer role of a run as its own process — `serve` broadcasts pre-trained skills (from `sisl skills`) and, in SISL runs, refines them.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;

/// The skill-trainer role.
#[derive(Debug, Parser)]
#[command(name = "sisl-skill-trainer", version)]
enum Cli {
    /// Broadcast the skills of a pre-training run to run RUN_ID until its learner stops.
    Serve(ServeArgs),
}

#[derive(Debug, clap::Args)]
struct ServeArgs {
    /// The run's resolved config.
    config: PathBuf,
    /// Pre-training run directory (from `sisl skills`).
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

fn main() -> ExitCode {
    sisl_config::cli::main(
        |_: &Cli| "skill-trainer".into(),
        |cli| {
            sisl_nets::allocator::keep_tensor_memory();
            let Cli::Serve(args) = cli;
            serve(&args)
        },
    )
}

fn serve(args: &ServeArgs) -> anyhow::Result<()> {
    sisl_protocol::shutdown::install();
    let setup = sisl_config::role::RoleSetup::load(&args.config, &args.run)?;
    match &args.refine {
        Some(dataset) => sisl_skill_trainer::refine::refine_skills(&setup, &args.skills, dataset, &args.out, args.resume),
        None => sisl_skill_trainer::serve::serve_skills(&setup, &args.skills, &args.out),
    }
}

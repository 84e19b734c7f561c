//! `sisl-learner`: the learner process of a run — waits for skills and actors, meta-trains, meta-tests, checkpoints, and tells everyone to stop.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use sisl_config::metrics_csv::MetricsCsv;
use sisl_config::role::RoleSetup;
use sisl_config::run_dir::{Pass, RunDir};
use sisl_envs::TaskSet;
use sisl_learner::checkpoint;
use sisl_learner::io::{Interrupted, LearnerIo};
use sisl_learner::report::columns;
use sisl_learner::transport::Transport;
use sisl_learner::{Learner, LearnerSetup};

/// Meta-train and meta-test the high level of run RUN_ID.
#[derive(Debug, Parser)]
#[command(name = "sisl-learner", version)]
struct Args {
    /// The run's resolved config (RUN_DIR/config.toml).
    config: PathBuf,
    #[arg(long)]
    run: String,
    /// Run directory (metrics, checkpoints).
    #[arg(long)]
    out: PathBuf,
    /// Actors to wait for; 0: as many as connect before none has joined for 3 s (actors started elsewhere).
    #[arg(long)]
    actors: usize,
    /// Skip meta-training: load RUN_DIR's learner checkpoint and run meta-test only.
    #[arg(long)]
    meta_test_only: bool,
    /// Continue meta-training from RUN_DIR's learner checkpoint (`sisl run --resume`): its networks,
    /// buffers and iteration; metrics rows after the checkpoint are dropped and redone.
    #[arg(long, conflicts_with = "meta_test_only")]
    resume: bool,
    /// SISL with `sisl.online_start = "offline"`: the run's offline dataset, which every `B_on^i`
    /// starts from (the skill-trainer picks the same episodes from it).
    #[arg(long, value_name = "DATASET")]
    offline: Option<PathBuf>,
    /// Write a Chrome/Perfetto trace of the spans here.
    #[arg(long, value_name = "FILE")]
    trace: Option<PathBuf>,
}

fn main() -> ExitCode {
    sisl_config::cli::main(
        |_: &Args| "learner".into(),
        |args| {
            let _trace = sisl_config::cli::start_role(args.trace.as_deref());
            run(&args)
        },
    )
}

fn run(args: &Args) -> anyhow::Result<()> {
    let RoleSetup { config, world, names, dims, .. } = RoleSetup::load(&args.config, &args.run)?;
    let _ = rayon::ThreadPoolBuilder::new().num_threads(config.run.threads).build_global();
    let train_tasks = world.num_tasks(TaskSet::Train);
    let test_goals = (0..world.num_tasks(TaskSet::Test)).map(|t| world.goal(TaskSet::Test, t)).collect::<Result<Option<Vec<_>>, _>>()?;
    let mut io = LearnerIo::open(&config, &names, dims, train_tasks)?;
    let template = config.skills.model.clone().for_dims(dims.state, dims.action).init(&config.run.device.training());
    // SAC runs have no skill-trainer: the (unused) skill model stays at its initial weights, version 0.
    let (skills, skill_version) =
        if config.run.algo.uses_skills() { io.wait_for_skills(template, Duration::from_secs(600))? } else { (template, 0) };
    let dir = RunDir::new(&args.out);
    let pass = if args.meta_test_only { Pass::MetaTest } else { Pass::Run };
    let (metrics_path, returns_path) = (dir.metrics(pass), dir.returns(pass));
    let (metrics, returns) = if args.resume {
        let (_, state) = checkpoint::load(&dir.learner_checkpoint())?;
        for path in [&metrics_path, &returns_path] {
            checkpoint::keep_train_rows_up_to(path, state.iteration)?;
        }
        let returns = std::fs::OpenOptions::new().append(true).open(&returns_path)?;
        (MetricsCsv::append(&metrics_path, &columns())?, returns)
    } else {
        let mut returns = std::fs::File::create(&returns_path)?;
        std::io::Write::write_all(&mut returns, b"phase,iteration,task,return,success,policy\n")?;
        (MetricsCsv::create(&metrics_path, &columns())?, returns)
    };
    let setup = LearnerSetup {
        config,
        dims,
        train_tasks,
        test_goals: test_goals.unwrap_or_default(),
        skills,
        skill_version,
        io: Box::new(io),
        actors: args.actors,
        run_dir: args.out.clone(),
        pass,
        metrics,
        returns,
    };
    let mut learner = Learner::new(setup);
    if args.resume {
        learner.resume()?;
    } else if !args.meta_test_only {
        learner.start(args.offline.as_deref())?;
    }
    learner.connect_actors(args.actors)?;
    let result = drive(&mut learner, args.meta_test_only, world.num_tasks(TaskSet::Test));
    if let Err(e) = &result
        && e.is::<Interrupted>()
        && !args.meta_test_only
        && learner.meta_trains()
    {
        learner.checkpoint()?;
        eprintln!("learner: final checkpoint written at iteration {}", learner.clock.iteration);
    }
    learner.stop()?;
    // Give subscribers a moment to read the stop before the service goes away with this process.
    std::thread::sleep(Duration::from_millis(100));
    result
}

fn drive(learner: &mut Learner, meta_test_only: bool, test_tasks: usize) -> anyhow::Result<()> {
    if !meta_test_only {
        learner.meta_train()?;
    } else if learner.meta_trains() {
        learner.restore()?;
    }
    let outcome = learner.meta_test(test_tasks)?;
    let pass = if meta_test_only { Pass::MetaTest } else { Pass::Run };
    learner.write_summary(&outcome, pass)
}

//! `sisl-actor`: one actor process of a run — follows the newest skills and policies, runs the episodes the learner orders for it, exits when told to stop or when the learner is gone.

use std::collections::HashSet;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::Parser;
use sisl_actor::NetsCache;
use sisl_actor::rollout::{RolloutContext, run_order};
use sisl_config::role::RoleSetup;
use sisl_protocol::{BlobKind, BlobSubscriber, Control, MAX_ACTORS, TrajectoryPublisher, WorkOrder, shutdown};

/// Run episodes for the learner of run RUN_ID.
#[derive(Debug, Parser)]
#[command(name = "sisl-actor", version)]
struct Args {
    /// The run's resolved config (RUN_DIR/config.toml).
    config: PathBuf,
    /// Run id the services are namespaced by.
    #[arg(long)]
    run: String,
    /// This actor's id, 0-based: the learner addresses episodes to it.
    #[arg(long)]
    id: u32,
    /// Most episodes this actor steps at once (its environments).
    #[arg(long, default_value_t = 128)]
    max_envs: usize,
    /// Write a Chrome/Perfetto trace of the spans here.
    #[arg(long, value_name = "FILE")]
    trace: Option<PathBuf>,
}

fn main() -> ExitCode {
    sisl_config::cli::main(
        |args: &Args| format!("actor {}", args.id),
        |args| {
            let _trace = sisl_config::cli::start_role(args.trace.as_deref());
            run(&args)
        },
    )
}

fn run(args: &Args) -> anyhow::Result<()> {
    let setup = RoleSetup::load(&args.config, &args.run)?;
    sisl_protocol::name_this_process(&setup.names.actor_node(args.id));
    let _ = rayon::ThreadPoolBuilder::new().num_threads(1).build_global();
    let device = burn::tensor::Device::flex();
    let mut nets = NetsCache::new(&setup, &device)?;
    let RoleSetup { world, names, dims, .. } = setup;
    let mut control = BlobSubscriber::new(&names.control(), BlobKind::Control, sisl_protocol::CONTROL_LAYOUT)?;
    let mut publisher = TrajectoryPublisher::new(&names.trajectories(), dims, MAX_ACTORS, args.max_envs)?;
    let run_hash = names.run().hash();
    let mut pending: Option<WorkOrder> = None;
    let mut done: (u32, HashSet<u64>) = (u32::MAX, HashSet::new());
    let mut learner_seen = false;
    let mut idle_since = Instant::now();
    while !shutdown::requested() {
        nets.poll()?;
        while let Some(blob) = control.try_receive()? {
            learner_seen = true;
            match Control::from_bytes(&blob.bytes) {
                Ok(Control::Stop) => return Ok(()),
                Ok(Control::Work(order)) => pending = Some(order),
                Ok(Control::Refresh { .. }) => {}
                Err(e) => eprintln!("warning: actor {}: dropped a control message: {e}", args.id),
            }
        }
        if let Some(order) = pending.take() {
            if order.iteration != done.0 {
                done = (order.iteration, HashSet::new());
            }
            // A re-sent order (the learner reassigning a dead actor's episodes) repeats the
            // episodes this actor already ran: those are not run twice.
            let mine: Vec<_> = order.episodes.iter().filter(|e| e.actor == args.id && !done.1.contains(&e.episode)).cloned().collect();
            if mine.is_empty() {
                continue;
            }
            if !nets.ready(&order, &mine) {
                pending = Some(order);
                std::thread::sleep(Duration::from_millis(1));
                continue;
            }
            let _span = tracing::info_span!("order", iteration = order.iteration, episodes = mine.len()).entered();
            for chunk in mine.chunks(args.max_envs) {
                let ctx = RolloutContext { world: &world, dims, actor: args.id, run_hash, iteration: order.iteration, device: &device };
                run_order(chunk, &nets, &mut publisher, &ctx)?;
                done.1.extend(chunk.iter().map(|e| e.episode));
            }
            idle_since = Instant::now();
            continue;
        }
        if learner_seen && control.publishers() == 0 {
            anyhow::bail!("the learner of run {} is gone", args.run);
        }
        if !learner_seen && idle_since.elapsed() > Duration::from_secs(600) {
            anyhow::bail!("no learner of run {} appeared within 600 s", args.run);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    Ok(())
}

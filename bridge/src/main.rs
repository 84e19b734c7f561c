//! `sisl-bridge`: one bridge process of a run — on the learner's host with `--listen`, on an actor host with `--connect`.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use sisl_config::role::RoleSetup;
use sisl_protocol::shutdown;

/// Carry run RUN_ID's services between this host and another over zenoh.
#[derive(Debug, Parser)]
#[command(name = "sisl-bridge", version)]
struct Args {
    /// The run's resolved config (RUN_DIR/config.toml).
    config: PathBuf,
    /// Run id the services are namespaced by.
    #[arg(long)]
    run: String,
    /// On the learner's host: zenoh endpoints to accept actor hosts on (e.g. tcp/0.0.0.0:7447).
    #[arg(long, value_name = "ENDPOINT", required_unless_present = "connect", conflicts_with = "connect")]
    listen: Vec<String>,
    /// On an actor host: the learner host's bridge (e.g. tcp/learner-host:7447).
    #[arg(long, value_name = "ENDPOINT")]
    connect: Vec<String>,
    /// How long to keep relaying after the learner's Stop, so it reaches every actor.
    #[arg(long, value_name = "MS", default_value_t = 2000)]
    linger_ms: u64,
}

fn main() -> ExitCode {
    sisl_config::cli::main(
        |args: &Args| format!("bridge ({})", side(args)),
        |args| {
            shutdown::install();
            let setup = RoleSetup::load(&args.config, &args.run)?;
            let linger = Duration::from_millis(args.linger_ms);
            let c = if args.connect.is_empty() {
                sisl_bridge::hub::run(&setup, args.listen.clone(), linger)
            } else {
                sisl_bridge::remote::run(&setup, args.connect.clone(), linger)
            }?;
            eprintln!(
                "sisl-bridge ({}): done: {} blobs, {} trajectories relayed, {} messages dropped",
                side(&args),
                c.blobs,
                c.trajectories,
                c.dropped
            );
            Ok(())
        },
    )
}

/// Which side of the bridge this process is.
fn side(args: &Args) -> &'static str {
    if args.connect.is_empty() { "learner host" } else { "actor host" }
}

//! `sisl meta-test RUN_DIR`: re-runs meta-test (Algorithm 2) from a run's learner checkpoint with fresh actors, writing `metrics-meta-test.csv`.

use anyhow::Context;
use sisl_config::cli::{Interrupted, bad_input};
use sisl_config::run_dir::{Pass, RunDir};

use crate::cli::MetaTestArgs;
use crate::launch::{RunInfo, launch};
use crate::supervise::Outcome;

pub fn run(args: MetaTestArgs) -> anyhow::Result<()> {
    let dir = RunDir::new(&args.run_dir);
    let mut info = RunInfo::read(&dir)?;
    // SPiRL and SAC have nothing meta-trained to load: their meta-test trains every policy from scratch.
    if info.algo.meta_trains() && !dir.learner_state().exists() {
        return Err(bad_input(format!("{} has no learner checkpoint", args.run_dir.display())));
    }
    if let Some(n) = args.actors {
        info.actors = n;
    }
    info.run_id = format!("{}-mt{}", info.run_id.chars().take(50).collect::<String>(), std::process::id() % 100_000);
    let outcome = launch(&args.run_dir, &info, &["--meta-test-only"], "meta-test.log", None).context("meta-test")?;
    if outcome == Outcome::Interrupted {
        return Err(Interrupted.into());
    }
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.summary(Pass::MetaTest))?)?;
    println!("meta-test complete: final test return {:.3}", summary["final_test_return"].as_f64().unwrap_or(f64::NAN));
    Ok(())
}

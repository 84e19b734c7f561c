//! Launching a prepared run's roles as processes: what `run.json` records, the roles' command lines, supervision and the leftovers check, and how a run ends.

use std::path::{Path, PathBuf};

use anyhow::Context;
use sisl_config::Algo;
use sisl_config::cli::Interrupted;
use sisl_config::run_dir::{Pass, RunDir};
use sisl_core::cpu::{Who, cpu_seconds};
use sisl_protocol::{RunId, ServiceNames, clean_dead_nodes, services_with_prefix};

use crate::plot;
use crate::supervise::{Outcome, Role, role_binary, supervise};

/// What a run directory records about how it was launched (`sisl meta-test` reads it back).
#[derive(Debug, serde::Serialize, serde::Deserialize)]
pub struct RunInfo {
    pub run_id: String,
    pub algo: Algo,
    pub actors: usize,
    pub dataset: PathBuf,
    pub skills: PathBuf,
}

impl RunInfo {
    /// The `run.json` of a run directory; a missing or malformed one is bad input.
    pub fn read(dir: &RunDir) -> anyhow::Result<RunInfo> {
        let path = dir.info();
        let text = std::fs::read(&path)
            .map_err(|e| sisl_config::cli::bad_input(format!("cannot read {}: {e} (is it a `sisl run` directory?)", path.display())))?;
        serde_json::from_slice(&text).map_err(|e| sisl_config::cli::bad_input(format!("{}: {e}", path.display())))
    }
}

/// A run id unique on this host: the services of two runs never meet.
pub fn fresh_run_id() -> RunId {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.subsec_nanos());
    RunId::new(&format!("r{}-{:08x}", std::process::id(), nanos)).expect("a valid id")
}

/// Where role `name` writes its part of a `--trace`.
fn trace_part(run_dir: &Path, name: &str) -> PathBuf {
    run_dir.join(format!(".trace-{name}.json"))
}

/// Actor `id` of a run.
pub fn actor_role(run_dir: &Path, info: &RunInfo, id: usize) -> anyhow::Result<Role> {
    let config = RunDir::new(run_dir).config().display().to_string();
    Ok(Role {
        name: format!("actor-{id}"),
        program: role_binary("sisl-actor")?,
        args: vec![config, "--run".into(), info.run_id.clone(), "--id".into(), id.to_string()],
        restart: true,
    })
}

/// The roles of a run: skill-trainer (not in SAC runs, which have no skills), learner (the clock),
/// actors; with `trace`, the learner and actors write trace parts.
pub fn roles(run_dir: &Path, info: &RunInfo, learner_extra: &[&str], trace: bool) -> anyhow::Result<Vec<Role>> {
    let dir = RunDir::new(run_dir);
    let config = dir.config().display().to_string();
    let out = run_dir.display().to_string();
    let meta_test_only = learner_extra.contains(&"--meta-test-only");
    // SISL: the skill-trainer refines during meta-training; a meta-test serves the last refined skills.
    let refined = dir.refined_skills();
    let skills = if meta_test_only && refined.join("checkpoints/model.bpk").exists() { refined } else { info.skills.clone() };
    let mut serve_args = vec!["serve".into(), config.clone(), "--skills".into(), skills.display().to_string()];
    serve_args.extend(["--run".into(), info.run_id.clone(), "--out".into(), out.clone()]);
    if info.algo.refines_skills() && !meta_test_only {
        serve_args.extend(["--refine".into(), info.dataset.display().to_string()]);
        if learner_extra.contains(&"--resume") {
            serve_args.push("--resume".into());
        }
    }
    let skill_trainer =
        Role { name: "skill-trainer".into(), program: role_binary("sisl-skill-trainer")?, args: serve_args, restart: false };
    let mut roles: Vec<Role> = info.algo.uses_skills().then_some(skill_trainer).into_iter().collect();
    let mut learner_args: Vec<String> = [config.as_str(), "--run", &info.run_id, "--out", &out, "--actors", &info.actors.to_string()]
        .iter()
        .map(|s| s.to_string())
        .chain(learner_extra.iter().map(|s| s.to_string()))
        .collect();
    if info.algo.refines_skills() && !meta_test_only {
        // B_on may start from the offline data (sisl.online_start), in the learner as in the skill-trainer.
        learner_args.extend(["--offline".into(), info.dataset.display().to_string()]);
    }
    roles.push(Role { name: "learner".into(), program: role_binary("sisl-learner")?, args: learner_args, restart: false });
    for i in 0..info.actors {
        roles.push(actor_role(run_dir, info, i)?);
    }
    if trace {
        for role in roles.iter_mut().filter(|r| r.name != "skill-trainer") {
            role.args.extend(["--trace".to_string(), trace_part(run_dir, &role.name).display().to_string()]);
        }
    }
    Ok(roles)
}

/// Launches the roles and checks that nothing of the run is left in shared memory afterwards.
pub fn launch(run_dir: &Path, info: &RunInfo, learner_extra: &[&str], log_name: &str, trace: Option<&Path>) -> anyhow::Result<Outcome> {
    let cleaned = clean_dead_nodes();
    if cleaned > 0 {
        eprintln!("sisl: removed the shared-memory leftovers of {cleaned} dead iceoryx2 nodes");
    }
    let roles = roles(run_dir, info, learner_extra, trace.is_some())?;
    let names: Vec<String> = roles.iter().filter(|r| r.name != "skill-trainer").map(|r| r.name.clone()).collect();
    let clock = roles.iter().position(|r| r.name == "learner").expect("every run has a learner");
    let (started, cpu_before) = (std::time::Instant::now(), cpu_seconds(Who::Children));
    let outcome = supervise(roles, clock, Some(&run_dir.join(log_name)));
    record_resources(run_dir, log_name, started.elapsed().as_secs_f64(), cpu_seconds(Who::Children) - cpu_before)?;
    if let Some(out) = trace {
        let parts: Vec<(String, PathBuf)> = names.iter().map(|n| (n.clone(), trace_part(run_dir, n))).collect();
        let events = sisl_config::trace::merge(&parts, out).with_context(|| format!("writing the trace {}", out.display()))?;
        eprintln!("sisl: trace of {} roles ({events} events) in {}", parts.len(), out.display());
    }
    let prefix = ServiceNames::new(RunId::new(&info.run_id)?).prefix();
    let left = services_with_prefix(&prefix).unwrap_or_default();
    if !left.is_empty() {
        clean_dead_nodes();
        let still = services_with_prefix(&prefix).unwrap_or_default();
        if !still.is_empty() {
            eprintln!("warning: iceoryx2 services of the run remain: {}", still.join(", "));
        }
    }
    outcome
}

/// Appends the launch's wall and its roles' CPU seconds to the run's `resources.csv`.
fn record_resources(run_dir: &Path, log_name: &str, wall_s: f64, cpu_s: f64) -> anyhow::Result<()> {
    use std::io::Write;
    let path = RunDir::new(run_dir).resources();
    let fresh = !path.exists();
    let mut f = std::fs::OpenOptions::new().create(true).append(true).open(&path).with_context(|| format!("writing {}", path.display()))?;
    if fresh {
        writeln!(f, "launch,wall_s,cpu_s")?;
    }
    writeln!(f, "{},{wall_s:.3},{cpu_s:.3}", log_name.trim_end_matches(".log"))?;
    Ok(())
}

/// A failed run that left a learner checkpoint says how to continue it.
pub fn with_resume_hint(e: anyhow::Error, run_dir: &Path) -> anyhow::Error {
    if RunDir::new(run_dir).learner_state().exists() {
        anyhow::anyhow!("{e:#}; continue it with `sisl run --resume {}`", run_dir.display())
    } else {
        e
    }
}

/// After the roles ended: the plots, and the summary line (or the interruption).
pub fn finish(run_dir: &Path, outcome: Outcome) -> anyhow::Result<()> {
    plot::run_plots(run_dir)?;
    if outcome == Outcome::Interrupted {
        return Err(Interrupted.into());
    }
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(RunDir::new(run_dir).summary(Pass::Run))?)?;
    println!(
        "run complete: final test return {:.3} after {} iterations, {:.0} s; results in {}",
        summary["final_test_return"].as_f64().unwrap_or(f64::NAN),
        summary["iterations"],
        summary["wall_s"].as_f64().unwrap_or(f64::NAN),
        run_dir.display()
    );
    Ok(())
}

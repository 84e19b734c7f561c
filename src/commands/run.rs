//! `sisl run`: resolves the config and flags, prepares the cached dataset and skills, writes the run directory, launches skill-trainer, learner and actors as processes, and reports.

use std::path::{Path, PathBuf};

use anyhow::Context;
use sisl_config::{Algo, Config};
use sisl_protocol::{RunId, ServiceNames, clean_dead_nodes, services_with_prefix};

use super::{run_cache, run_plot};
use crate::cli::RunArgs;
use crate::failure::{Interrupted, bad_input};
use crate::supervise::{Outcome, Role, role_binary, supervise};

/// What a run directory records about how it was launched (`sisl meta-test` reads it back).
#[derive(Debug, serde::Serialize, serde::Deserialize)]
pub struct RunInfo {
    pub run_id: String,
    pub algo: String,
    pub actors: usize,
    pub dataset: PathBuf,
    pub skills: PathBuf,
}

fn absolute(p: &Path) -> PathBuf {
    let p = if p.as_os_str().is_empty() { Path::new(".") } else { p };
    std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf())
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
    let config = run_dir.join("config.toml").display().to_string();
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
    let config = run_dir.join("config.toml").display().to_string();
    let out = run_dir.display().to_string();
    let meta_test_only = learner_extra.contains(&"--meta-test-only");
    // SISL: the skill-trainer refines during meta-training; a meta-test serves the last refined skills.
    let refined = run_dir.join("skills");
    let skills = if meta_test_only && refined.join("checkpoints/model.bpk").exists() { refined } else { info.skills.clone() };
    let mut serve_args = vec!["serve".into(), config.clone(), "--skills".into(), skills.display().to_string()];
    serve_args.extend(["--run".into(), info.run_id.clone(), "--out".into(), out.clone()]);
    if info.algo == Algo::Sisl.name() && !meta_test_only {
        serve_args.extend(["--refine".into(), info.dataset.display().to_string()]);
        if learner_extra.contains(&"--resume") {
            serve_args.push("--resume".into());
        }
    }
    let skill_trainer =
        Role { name: "skill-trainer".into(), program: role_binary("sisl-skill-trainer")?, args: serve_args, restart: false };
    let uses_skills = Algo::parse(&info.algo).map_err(bad_input)?.uses_skills();
    let mut roles: Vec<Role> = uses_skills.then_some(skill_trainer).into_iter().collect();
    let mut learner_args: Vec<String> = [config.as_str(), "--run", &info.run_id, "--out", &out, "--actors", &info.actors.to_string()]
        .iter()
        .map(|s| s.to_string())
        .chain(learner_extra.iter().map(|s| s.to_string()))
        .collect();
    if info.algo == Algo::Sisl.name() && !meta_test_only {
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
    let outcome = supervise(roles, clock, Some(&run_dir.join(log_name)));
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

/// Writes `run_dir`'s path into `pointer` (write then rename: a reader sees the old or the new path).
fn write_pointer(pointer: &Path, run_dir: &Path) -> anyhow::Result<()> {
    if let Some(dir) = pointer.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let tmp = pointer.with_extension("tmp");
    std::fs::write(&tmp, format!("{}\n", run_dir.display())).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, pointer).with_context(|| format!("writing {}", pointer.display()))?;
    Ok(())
}

pub fn run(args: RunArgs) -> anyhow::Result<()> {
    if let Some(run_dir) = &args.resume {
        return super::resume::resume(run_dir, args.actors, args.trace.as_deref());
    }
    let config_path = args.config.clone().expect("clap requires CONFIG without --resume");
    let mut overrides = args.set.clone();
    // An empty --algo= (docker compose's unset SISL_ALGO) means the config's own.
    if let Some(a) = args.algo.as_ref().filter(|a| !a.is_empty()) {
        Algo::parse(a).map_err(|e| bad_input(format!("--algo: {e}")))?;
        overrides.push(format!("run.algo={a}"));
    }
    if let Some(n) = args.actors {
        overrides.push(format!("run.actors={n}"));
    }
    if let Some(s) = args.seed {
        overrides.push(format!("run.seed={s}"));
    }
    let base = Config::load(&config_path).map_err(bad_input)?;
    overrides.push(format!("base_dir={:?}", absolute(&base.base_dir).display().to_string()));
    let config = Config::load_with_overrides(&config_path, &overrides).map_err(bad_input)?;
    let world = config.world.load(&config.base_dir).map_err(|e| bad_input(format!("config {}: {e}", config.path.display())))?;
    let run_dir = match &args.out {
        Some(d) => d.clone(),
        None => {
            let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
            PathBuf::from("runs").join(format!("{}__{}__{}__{secs}", world.name(), config.run.algo.name(), config.run.seed))
        }
    };
    if run_dir.join("config.toml").exists() {
        return Err(bad_input(format!("{} already holds a run: choose another --out", run_dir.display())));
    }
    // SAC and SAC+RND learn from their own episodes only: no offline data, no skills.
    let (dataset, skills) = if config.run.algo.uses_skills() {
        let dataset = run_cache::dataset(&config, &world, &args.cache)?;
        let skills = run_cache::skills(&config, &dataset, &args.cache)?;
        (absolute(&dataset), absolute(&skills))
    } else {
        (PathBuf::new(), PathBuf::new())
    };
    std::fs::create_dir_all(&run_dir).with_context(|| format!("creating {}", run_dir.display()))?;
    std::fs::write(run_dir.join("config.toml"), &config.text).with_context(|| format!("writing {}", run_dir.display()))?;
    let info = RunInfo {
        run_id: fresh_run_id().as_str().to_string(),
        algo: config.run.algo.name().into(),
        actors: config.run.actors,
        dataset,
        skills,
    };
    std::fs::write(run_dir.join("run.json"), serde_json::to_vec_pretty(&info)?)?;
    if let Some(pointer) = &args.prepare_only {
        write_pointer(pointer, &absolute(&run_dir))?;
        eprintln!(
            "sisl: run {} prepared in {}; start its roles with `sisl role ROLE {}`",
            info.run_id,
            run_dir.display(),
            pointer.display()
        );
        return Ok(());
    }
    eprintln!("sisl: run {} in {} with {} actors", info.run_id, run_dir.display(), info.actors);
    let outcome = launch(&run_dir, &info, &[], "run.log", args.trace.as_deref()).map_err(|e| with_resume_hint(e, &run_dir))?;
    finish(&run_dir, outcome)
}

/// A failed run that left a learner checkpoint says how to continue it.
pub fn with_resume_hint(e: anyhow::Error, run_dir: &Path) -> anyhow::Error {
    if run_dir.join("checkpoints/learner/state.json").exists() {
        anyhow::anyhow!("{e:#}; continue it with `sisl run --resume {}`", run_dir.display())
    } else {
        e
    }
}

/// After the roles ended: the plots, and the summary line (or the interruption).
pub fn finish(run_dir: &Path, outcome: Outcome) -> anyhow::Result<()> {
    run_plot::learning_curves(run_dir).context("plotting the learning curves")?;
    if outcome == Outcome::Interrupted {
        return Err(Interrupted.into());
    }
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(run_dir.join("summary.json"))?)?;
    println!(
        "run complete: final test return {:.3} after {} iterations, {:.0} s; results in {}",
        summary["final_test_return"].as_f64().unwrap_or(f64::NAN),
        summary["iterations"],
        summary["wall_s"].as_f64().unwrap_or(f64::NAN),
        run_dir.display()
    );
    Ok(())
}

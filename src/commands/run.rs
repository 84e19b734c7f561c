//! `sisl run`: resolves the config and flags, prepares the cached dataset and skills, writes the run directory, launches skill-trainer, learner and actors as processes, and reports.

use std::path::{Path, PathBuf};

use anyhow::Context;
use sisl_config::cli::bad_input;
use sisl_config::run_dir::RunDir;
use sisl_config::{Algo, Config};

use super::run_cache;
use crate::cli::RunArgs;
use crate::launch::{RunInfo, finish, fresh_run_id, launch, with_resume_hint};

/// `p` made absolute where it exists (as given where it does not).
fn absolute(p: &Path) -> PathBuf {
    let p = if p.as_os_str().is_empty() { Path::new(".") } else { p };
    std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf())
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
    let dir = RunDir::new(&run_dir);
    if dir.config().exists() {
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
    std::fs::write(dir.config(), &config.text).with_context(|| format!("writing {}", run_dir.display()))?;
    let info = RunInfo { run_id: fresh_run_id().as_str().to_string(), algo: config.run.algo, actors: config.run.actors, dataset, skills };
    std::fs::write(dir.info(), serde_json::to_vec_pretty(&info)?)?;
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

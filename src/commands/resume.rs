//! `sisl run --resume RUN_DIR`: continues an interrupted run (a killed learner, a stopped `sisl run`) from its learner checkpoint with fresh roles under a new run id; iteration numbers go on and the run ends like any other.

use std::path::Path;

use sisl_config::cli::bad_input;
use sisl_config::run_dir::{Pass, RunDir};

use crate::launch::{RunInfo, finish, fresh_run_id, launch, with_resume_hint};

pub fn resume(run_dir: &Path, actors: Option<usize>, trace: Option<&Path>) -> anyhow::Result<()> {
    let dir = RunDir::new(run_dir);
    let mut info = RunInfo::read(&dir)?;
    if dir.summary(Pass::Run).exists() {
        return Err(bad_input(format!("{} is complete (summary.json): nothing to resume", run_dir.display())));
    }
    if !info.algo.meta_trains() {
        return Err(bad_input(format!("{} is a {} run: it has no meta-training to resume; rerun it", run_dir.display(), info.algo.name())));
    }
    let state = dir.learner_state();
    if !state.exists() {
        return Err(bad_input(format!("{} has no learner checkpoint to resume from ({})", run_dir.display(), state.display())));
    }
    if let Some(n) = actors {
        info.actors = n;
    }
    // Fresh services: whatever the dead run left in shared memory is not reused.
    info.run_id = fresh_run_id().as_str().to_string();
    eprintln!("sisl: resuming {} as run {} with {} actors", run_dir.display(), info.run_id, info.actors);
    let outcome = launch(run_dir, &info, &["--resume"], "resume.log", trace).map_err(|e| with_resume_hint(e, run_dir))?;
    finish(run_dir, outcome)
}

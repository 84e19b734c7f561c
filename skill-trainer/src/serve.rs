//! The skill-trainer in a SiMPL run: broadcasts the pre-trained skills (frozen during meta-training) and stays up until the learner says stop.

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::Context;
use sisl_config::role::RoleSetup;
use sisl_nets::weights::load_bytes;
use sisl_protocol::{BlobKind, BlobSubscriber, Control, shutdown};

use crate::broadcast::SkillBroadcaster;
use crate::checkpoint;

/// Publishes the skills of the pre-training run `skills_dir` as version 1 on the role's run,
/// logging to `run_dir/published.jsonl`, then waits for the learner's stop (or a signal).
pub fn serve_skills(role: &RoleSetup, skills_dir: &Path, run_dir: &Path) -> anyhow::Result<()> {
    let (config, names, run) = (&role.config, &role.names, role.names.run().as_str());
    let (bytes, state) = checkpoint::load(&skills_dir.join("checkpoints"))?;
    let (s, a) = (role.spec.obs_dim, role.spec.act_dim);
    let device = burn::tensor::Device::flex();
    let template = config.skills.model.clone().for_dims(s, a).init(&device);
    let model = load_bytes(template, &bytes).with_context(|| format!("skills of {}", skills_dir.display()))?;
    let mut control = BlobSubscriber::new(&names.control(), BlobKind::Control, sisl_protocol::CONTROL_LAYOUT)?;
    let mut broadcaster = SkillBroadcaster::new(run, &model, run_dir)?;
    let version = broadcaster.publish(state.step, &model, &bytes)?;
    eprintln!("skill-trainer: serving skills v{version} (step {}) of {}", state.step, skills_dir.display());
    let mut watch = LearnerWatch::new(run);
    while !shutdown::requested() {
        broadcaster.refresh()?;
        while let Some(b) = control.try_receive()? {
            if matches!(Control::from_bytes(&b.bytes), Ok(Control::Stop)) {
                return Ok(());
            }
        }
        watch.check(&control)?;
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(())
}

/// Ends the skill-trainer with an error when the learner it serves is gone, or never came.
pub struct LearnerWatch {
    run: String,
    started: Instant,
    seen: bool,
}

impl LearnerWatch {
    pub fn new(run: &str) -> Self {
        LearnerWatch { run: run.into(), started: Instant::now(), seen: false }
    }

    /// Errs once the learner's control publisher has gone away, or none appeared within 600 s.
    pub fn check(&mut self, control: &BlobSubscriber) -> anyhow::Result<()> {
        if control.publishers() > 0 {
            self.seen = true;
        } else if self.seen {
            anyhow::bail!("the learner of run {} is gone", self.run);
        } else if self.started.elapsed() > Duration::from_secs(600) {
            anyhow::bail!("no learner of run {} appeared within 600 s", self.run);
        }
        Ok(())
    }
}

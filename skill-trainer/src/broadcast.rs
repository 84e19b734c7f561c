//! Broadcasting skill weights over iceoryx2 with a version number, and a log of what was sent (version, step, probe outputs) for checking receivers.

use std::io::Write;
use std::path::{Path, PathBuf};

use sisl_core::atomic_file::write_atomic;
use sisl_nets::SkillModel;
use sisl_protocol::{BlobKind, BlobPublisher, RunId, ServiceNames};

/// Publishes each new version of the skills on `sisl/{run}/skills` and appends a line to `published.jsonl`;
/// with [`SkillBroadcaster::keep_versions`], also writes each version's weights to a file.
pub struct SkillBroadcaster {
    publisher: BlobPublisher,
    log: std::fs::File,
    versions: Option<PathBuf>,
    pub service: String,
}

impl SkillBroadcaster {
    pub fn new(run: &str, model: &SkillModel, run_dir: &Path) -> anyhow::Result<Self> {
        let names = ServiceNames::new(RunId::new(run).map_err(anyhow::Error::from)?);
        let service = names.skills();
        let publisher = BlobPublisher::new(&service, BlobKind::Skills, &model.config().layout()).map_err(anyhow::Error::from)?;
        let path = run_dir.join("published.jsonl");
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))?;
        Ok(SkillBroadcaster { publisher, log, versions: None, service })
    }

    /// Keeps every version published from now on as `dir/v{version:04}.bpk` (a resumed run's
    /// re-published versions replace theirs).
    pub fn keep_versions(&mut self, dir: PathBuf) {
        self.versions = Some(dir);
    }

    /// Hands the newest version to subscribers that joined since it was sent.
    pub fn refresh(&self) -> anyhow::Result<()> {
        self.publisher.refresh().map_err(anyhow::Error::from)
    }

    /// Numbers the next version `last + 1` (a resumed run goes on from its versions).
    pub fn continue_after(&mut self, last: u64) {
        self.publisher.continue_after(last);
    }

    /// Sends the model's weights; returns the version.
    pub fn publish(&mut self, step: usize, model: &SkillModel, bytes: &[u8]) -> anyhow::Result<u64> {
        let version = self.publisher.publish(step as u64, bytes).map_err(anyhow::Error::from)?;
        if let Some(dir) = &self.versions {
            let file = dir.join(format!("v{version:04}.bpk"));
            std::fs::create_dir_all(dir)
                .and_then(|()| write_atomic(&file, bytes))
                .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", file.display()))?;
        }
        let line = serde_json::json!({ "version": version, "step": step, "probe": model.probe_outputs() });
        writeln!(self.log, "{line}").map_err(anyhow::Error::from)?;
        Ok(version)
    }
}

/// Receives skill weights of `run`; calls `on_version` with each model decoded from them.
pub struct SkillReceiver {
    subscriber: sisl_protocol::BlobSubscriber,
    template: sisl_nets::SkillModelConfig,
    pub service: String,
}

impl SkillReceiver {
    pub fn new(run: &str, cfg: &sisl_nets::SkillModelConfig) -> anyhow::Result<Self> {
        let names = ServiceNames::new(RunId::new(run).map_err(anyhow::Error::from)?);
        let service = names.skills();
        let subscriber = sisl_protocol::BlobSubscriber::new(&service, BlobKind::Skills, &cfg.layout()).map_err(anyhow::Error::from)?;
        Ok(SkillReceiver { subscriber, template: cfg.clone(), service })
    }

    /// The next version, decoded, if one arrived: (version, step, model).
    pub fn try_receive(&mut self, device: &burn::tensor::Device) -> anyhow::Result<Option<(u64, u64, SkillModel)>> {
        match self.subscriber.try_receive().map_err(anyhow::Error::from)? {
            None => Ok(None),
            Some(w) => {
                let model = sisl_nets::weights::load_bytes(self.template.init(device), &w.bytes).map_err(anyhow::Error::from)?;
                Ok(Some((w.header.version, w.header.step, model)))
            }
        }
    }

    /// Blobs dropped for a bad header.
    pub fn rejected(&self) -> u64 {
        self.subscriber.rejected
    }
}

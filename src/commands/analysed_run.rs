//! A finished `sisl run` opened for the analyses (`skills-evolution`, `tsne`): its config, world, launch record and the skill versions it acted with.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use sisl_config::Config;
use sisl_config::cli::bad_input;
use sisl_config::run_dir::RunDir;
use sisl_envs::LoadedWorld;
use sisl_nets::SkillModel;

use crate::launch::RunInfo;

pub struct AnalysedRun {
    pub dir: RunDir,
    pub config: Config,
    pub world: LoadedWorld,
    pub info: RunInfo,
    /// `(version, weights file)`: every version a SISL run kept, else the pre-trained skills as version 1.
    pub versions: Vec<(u64, PathBuf)>,
    /// The iteration after which each refined version was published (from the refinement rows of
    /// `skills-online.csv`, where the version each iteration acted with is logged).
    refreshed_after: BTreeMap<u64, u64>,
    pub device: burn::tensor::Device,
}

impl AnalysedRun {
    pub fn open(run_dir: &Path) -> anyhow::Result<AnalysedRun> {
        let dir = RunDir::new(run_dir);
        let info = RunInfo::read(&dir)?;
        let config = Config::load(&dir.config()).map_err(|e| bad_input(format!("{}: not a run directory ({e})", run_dir.display())))?;
        let world = config.world.load(&config.base_dir).map_err(|e| bad_input(format!("config {}: {e}", config.path.display())))?;
        if !info.algo.uses_skills() {
            return Err(bad_input(format!("{}: a {} run has no skills", run_dir.display(), info.algo.name())));
        }
        let mut versions = dir.skill_version_files();
        if versions.is_empty() {
            if info.algo.refines_skills() {
                return Err(bad_input(format!(
                    "{}: no skill versions in {} (runs before the skill-trainer kept them have only the newest)",
                    run_dir.display(),
                    dir.skill_versions().display()
                )));
            }
            versions.push((1, info.skills.join("checkpoints/model.bpk")));
        }
        let refreshed_after = sisl_config::metrics_csv::read(&dir.skills_online())
            .ok()
            .and_then(|(header, rows)| {
                let (it, v) = (header.iter().position(|h| h == "iteration")?, header.iter().position(|h| h == "version")?);
                // Version k + 1 was published after the last iteration that acted with version k.
                Some(rows.iter().map(|r| (r[v] as u64 + 1, r[it] as u64)).collect::<BTreeMap<_, _>>())
            })
            .unwrap_or_default();
        let device = config.skills.device.inference();
        Ok(AnalysedRun { dir, config, world, info, versions, refreshed_after, device })
    }

    /// The skill model of a version's weights file.
    pub fn skills(&self, file: &Path) -> anyhow::Result<SkillModel> {
        let spec = self.world.spec();
        let bytes = std::fs::read(file).map_err(|e| bad_input(format!("cannot read {}: {e}", file.display())))?;
        let template = self.config.skills.model.clone().for_dims(spec.obs_dim, spec.act_dim).init(&self.device);
        sisl_nets::weights::load_bytes(template, &bytes).map_err(|e| bad_input(format!("{}: {e}", file.display())))
    }

    /// Up to `n` versions, evenly spaced from the first to the newest (both kept).
    pub fn spread_versions(&self, n: usize) -> Vec<(u64, PathBuf)> {
        spread(&self.versions, n)
    }

    /// What a version is, for a caption: "v1, pre-trained" or "v3, refreshed after iteration 20".
    pub fn version_caption(&self, version: u64) -> String {
        if version == 1 {
            return "v1, pre-trained".into();
        }
        match self.refreshed_after.get(&version) {
            Some(i) => format!("v{version}, refreshed after iteration {i}"),
            None => format!("v{version}"),
        }
    }
}

/// Up to `n` of `items`, evenly spaced, the first and the last always among them.
pub fn spread<T: Clone>(items: &[T], n: usize) -> Vec<T> {
    if items.len() <= n || n == 0 {
        return items.to_vec();
    }
    if n == 1 {
        return items[items.len() - 1..].to_vec();
    }
    (0..n).map(|k| items[(k * (items.len() - 1) + (n - 1) / 2) / (n - 1)].clone()).collect()
}

#[cfg(test)]
mod tests {
    use super::spread;

    #[test]
    fn spread_keeps_the_ends_and_spaces_the_rest() {
        let v: Vec<u32> = (1..=10).collect();
        assert_eq!(spread(&v, 4), vec![1, 4, 7, 10]);
        assert_eq!(spread(&v, 2), vec![1, 10]);
        assert_eq!(spread(&v, 1), vec![10]);
        assert_eq!(spread(&v, 12), v);
        assert_eq!(spread(&v[..3], 3), vec![1, 2, 3]);
    }
}

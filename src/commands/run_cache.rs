//! What `sisl run` prepares before launching roles: the offline dataset and the pre-trained skills, each cached by the parameters that make it, built atomically on first use.

use std::path::{Path, PathBuf};

use anyhow::Context;
use sisl_config::Config;
use sisl_config::cli::bad_input;
use sisl_core::atomic_file::AtomicFile;
use sisl_envs::LoadedWorld;
use sisl_envs::dataset::GenerateOptions;
use sisl_skill_trainer::{SkillRunOptions, train_skills};

use super::dataset::collect_with_progress;

/// FNV-1a of a text: a short, stable cache key.
fn key(text: &str) -> String {
    let h = text.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3));
    format!("{:012x}", h & 0xffff_ffff_ffff)
}

/// The run's dataset, generated into `cache/datasets/` unless it is there already.
pub fn dataset(config: &Config, world: &LoadedWorld, cache: &Path) -> anyhow::Result<PathBuf> {
    let noise = config.dataset.run_noise().map_err(|e| bad_input(format!("config {}: {e}", config.path.display())))?;
    let opts = GenerateOptions {
        noise,
        transitions: config.dataset.transitions,
        seed: config.dataset.seed,
        threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let name = format!("{}_{}_{}_s{}.npz", world.name(), noise.label(), opts.transitions, opts.seed);
    let path = cache.join("datasets").join(name);
    if path.exists() {
        eprintln!("sisl: dataset {} (cached)", path.display());
        return Ok(path);
    }
    std::fs::create_dir_all(path.parent().unwrap_or(cache)).with_context(|| format!("creating {}", cache.display()))?;
    eprintln!("sisl: collecting dataset {} ({} transitions, {})", path.display(), opts.transitions, noise.label());
    let out = AtomicFile::create(&path).map_err(bad_input)?;
    let (data, _stats) = collect_with_progress(world, &opts)?;
    data.write_into(out, &path).context("writing the dataset")?;
    Ok(path)
}

/// Skills pre-trained on `dataset` with the config's `[skills]`, under `cache/skills/`; trained
/// into a scratch directory and renamed when complete, so an interrupted pre-training is redone.
pub fn skills(config: &Config, dataset: &Path, cache: &Path) -> anyhow::Result<PathBuf> {
    let settings = serde_json::to_string(&config.skills).context("skill settings")?;
    let stem = dataset.file_stem().and_then(|s| s.to_str()).unwrap_or("dataset");
    let dir = cache.join("skills").join(format!("{stem}__{}", key(&settings)));
    if dir.join("summary.json").exists() {
        eprintln!("sisl: skills {} (cached)", dir.display());
        return Ok(dir);
    }
    let scratch = cache.join("skills").join(format!(".partial-{}-{}", std::process::id(), key(&settings)));
    let _ = std::fs::remove_dir_all(&scratch);
    eprintln!("sisl: pre-training skills for {} steps into {}", config.skills.steps, dir.display());
    let opts = SkillRunOptions {
        steps: None,
        checkpoint_every: None,
        progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
        publish: None,
    };
    let summary = train_skills(config, dataset, &scratch, &opts).map_err(|e| anyhow::anyhow!("pre-training the skills: {e}"));
    let summary = match summary {
        Ok(s) => s,
        Err(e) => {
            let _ = std::fs::remove_dir_all(&scratch);
            return Err(e);
        }
    };
    if dir.exists() {
        std::fs::remove_dir_all(&dir).with_context(|| format!("replacing {}", dir.display()))?;
    }
    std::fs::rename(&scratch, &dir).with_context(|| format!("moving the skills to {}", dir.display()))?;
    eprintln!("sisl: skills trained in {:.0} s, held-out mse {:.4}", summary.wall_seconds, summary.final_holdout_mse);
    Ok(dir)
}

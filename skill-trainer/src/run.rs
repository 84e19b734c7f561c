//! A whole skill pre-training run: dataset checks, the run directory, the training loop with a progress bar, metrics, checkpoints and a summary.

use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::module::Module;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use sisl_config::Config;
use sisl_core::rng::seeded;
use sisl_envs::dataset::OfflineDataset;

use crate::broadcast::SkillBroadcaster;
use crate::checkpoint::{self, CheckpointState};
use crate::trainer::{SkillTrainer, StepMetrics};
use crate::windows::Windows;
use sisl_config::metrics_csv::MetricsCsv;

/// Why a run could not be done: the input (exit code 2) or the machine (1).
#[derive(Debug, thiserror::Error)]
pub enum SkillRunError {
    #[error("{0}")]
    Input(String),
    #[error("{0}")]
    Io(String),
}

/// Run-time choices beside the config.
#[derive(Debug, Clone, Default)]
pub struct SkillRunOptions {
    /// Overrides `skills.steps`.
    pub steps: Option<usize>,
    /// Overrides `skills.checkpoint_every`.
    pub checkpoint_every: Option<usize>,
    /// Draw a progress bar (on a terminal).
    pub progress: bool,
    /// Publish the weights at every checkpoint on `sisl/{run}/skills`.
    pub publish: Option<String>,
}

/// What a finished run measured; also written to `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct SkillRunSummary {
    pub dataset: PathBuf,
    pub steps: usize,
    pub wall_seconds: f64,
    pub steps_per_second: f64,
    pub train_windows: usize,
    pub holdout_windows: usize,
    pub final_holdout_mse: f64,
    pub best_holdout_mse: f64,
    pub final_train_mse: f64,
}

/// Columns of `metrics.csv`: training terms averaged since the previous row, then the evaluations.
pub const COLUMNS: [&str; 11] =
    ["step", "epoch", "loss", "recon_nll", "kl_q", "kl_prior", "grad_norm", "steps_per_s", "train_mse", "holdout_mse", "wall_s"];

/// Held-out windows evaluated per epoch (evenly spaced, the same every time).
const EVAL_WINDOWS: usize = 4096;

fn io<'a>(what: &'a str, path: &'a Path) -> impl FnOnce(std::io::Error) -> SkillRunError + 'a {
    let what = what.to_string();
    move |e| SkillRunError::Io(format!("cannot {what} {}: {e}", path.display()))
}

/// Loads and checks a dataset against the config's world.
pub fn load_dataset(config: &Config, path: &Path) -> Result<OfflineDataset, SkillRunError> {
    let ds = OfflineDataset::read_npz(path).map_err(|e| SkillRunError::Input(format!("dataset: {e}")))?;
    let world = config.world.load(&config.base_dir).map_err(|e| SkillRunError::Input(format!("config {}: {e}", config.path.display())))?;
    let name = ds.metadata["world"].as_str().unwrap_or("?");
    if name != world.name() {
        return Err(SkillRunError::Input(format!("dataset {} is of world '{name}', the config is for '{}'", path.display(), world.name())));
    }
    let spec = world.spec();
    if (ds.obs_dim, ds.act_dim) != (spec.obs_dim, spec.act_dim) {
        return Err(SkillRunError::Input(format!(
            "dataset {} has observation/action sizes {}/{}, the world has {}/{}",
            path.display(),
            ds.obs_dim,
            ds.act_dim,
            spec.obs_dim,
            spec.act_dim
        )));
    }
    Ok(ds)
}

fn mean(acc: &[StepMetrics]) -> StepMetrics {
    let n = acc.len().max(1) as f64;
    let mut m = StepMetrics::default();
    for a in acc {
        m.loss += a.loss / n;
        m.recon += a.recon / n;
        m.kl_q += a.kl_q / n;
        m.kl_prior += a.kl_prior / n;
        m.grad_norm += a.grad_norm / n;
    }
    m
}

/// Sizes the process-wide rayon pool that burn's CPU backend uses; a pool already built (by an
/// earlier call) is kept, since rayon allows one global pool per process.
pub fn set_threads(threads: usize) {
    let _ = rayon::ThreadPoolBuilder::new().num_threads(threads.max(1)).build_global();
}

/// Trains the skill model of `config` on the dataset at `dataset`, writing everything into `run_dir`.
pub fn train_skills(config: &Config, dataset: &Path, run_dir: &Path, opts: &SkillRunOptions) -> Result<SkillRunSummary, SkillRunError> {
    let cfg = &config.skills;
    let steps = opts.steps.unwrap_or(cfg.steps);
    if steps == 0 {
        return Err(SkillRunError::Input("--steps must be at least 1".into()));
    }
    let checkpoint_every = opts.checkpoint_every.unwrap_or(cfg.checkpoint_every);
    if checkpoint_every == 0 {
        return Err(SkillRunError::Input("--checkpoint-every must be at least 1".into()));
    }
    if run_dir.join("metrics.csv").exists() {
        return Err(SkillRunError::Input(format!("{} already holds a skill run: choose another --out", run_dir.display())));
    }
    let ds = load_dataset(config, dataset)?;
    let windows = Windows::new(&ds, cfg.model.horizon, cfg.holdout_fraction, cfg.seed)
        .map_err(|e| SkillRunError::Input(format!("dataset {}: {e}", dataset.display())))?;
    std::fs::create_dir_all(run_dir).map_err(io("create", run_dir))?;
    std::fs::write(run_dir.join("config.toml"), &config.text).map_err(io("write", run_dir))?;
    let absolute = |p: &Path| {
        let p = if p.as_os_str().is_empty() { Path::new(".") } else { p };
        std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf())
    };
    let resolved = serde_json::json!({
        "skills": cfg,
        "dataset": absolute(dataset),
        "config_dir": absolute(&config.base_dir),
        "dataset_metadata": ds.metadata,
        "steps": steps,
    });
    std::fs::write(run_dir.join("skills.json"), serde_json::to_vec_pretty(&resolved).expect("settings serialise"))
        .map_err(io("write", run_dir))?;
    let metrics_path = run_dir.join("metrics.csv");
    let mut csv = MetricsCsv::create(&metrics_path, &COLUMNS).map_err(io("write", &metrics_path))?;

    set_threads(cfg.threads);
    let mut trainer = SkillTrainer::new(cfg, ds.obs_dim, ds.act_dim);
    let mut broadcaster = match &opts.publish {
        None => None,
        Some(run) => Some(SkillBroadcaster::new(run, trainer.model(), run_dir).map_err(|e| SkillRunError::Input(format!("{e:#}")))?),
    };
    let mut rng = seeded(cfg.seed, 0x5eed_0002);
    let holdout = windows.holdout_starts(EVAL_WINDOWS);
    let train_eval = windows.train_starts(EVAL_WINDOWS);
    let bar = if opts.progress { ProgressBar::new(steps as u64) } else { ProgressBar::hidden() };
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{bar:30}] {pos}/{len} steps  {per_sec}  eta {eta}  {msg}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    let started = Instant::now();
    let mut since = Instant::now();
    let mut acc = Vec::with_capacity(cfg.eval_every);
    let (mut best, mut last_holdout, mut last_train) = (f64::INFINITY, f64::NAN, f64::NAN);
    let ckpt_dir = run_dir.join("checkpoints");
    for step in 1..=steps {
        let batch = trainer.sample_batch(&windows, cfg.batch_size, &mut rng);
        let m = trainer.step(&batch);
        if !m.loss.is_finite() {
            return Err(SkillRunError::Io(format!("the loss became non-finite at step {step} (lr {} may be too high)", cfg.lr)));
        }
        acc.push(m);
        bar.inc(1);
        if step % cfg.eval_every == 0 || step == steps {
            let rate = acc.len() as f64 / since.elapsed().as_secs_f64();
            last_holdout = trainer.reconstruction_mse(&windows, &holdout);
            last_train = trainer.reconstruction_mse(&windows, &train_eval);
            best = best.min(last_holdout);
            let a = mean(&acc);
            let epoch = step.div_ceil(cfg.eval_every);
            csv.row(&[
                step as f64,
                epoch as f64,
                a.loss,
                a.recon,
                a.kl_q,
                a.kl_prior,
                a.grad_norm,
                rate,
                last_train,
                last_holdout,
                started.elapsed().as_secs_f64(),
            ])
            .map_err(io("write", &metrics_path))?;
            bar.set_message(format!("loss {:.3}  held-out mse {:.4}", a.loss, last_holdout));
            if !opts.progress {
                eprintln!(
                    "step {step}/{steps}: loss {:.4} recon {:.4} kl_q {:.3} kl_prior {:.3} | mse train {last_train:.5} held-out {last_holdout:.5} | {rate:.0} steps/s",
                    a.loss, a.recon, a.kl_q, a.kl_prior
                );
            }
            acc.clear();
            since = Instant::now();
        }
        if step % checkpoint_every == 0 || step == steps {
            let bytes = trainer.model_bytes();
            checkpoint::save(&ckpt_dir, &bytes, &trainer.optimizer_bytes(), &CheckpointState { step, holdout_mse: last_holdout })
                .map_err(io("write a checkpoint in", &ckpt_dir))?;
            if let Some(b) = broadcaster.as_mut() {
                let version = b.publish(step, &trainer.model().valid(), &bytes).map_err(|e| SkillRunError::Io(format!("{e:#}")))?;
                if !opts.progress {
                    eprintln!("published skills version {version} (step {step}) on {}", b.service);
                }
            }
        }
    }
    bar.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    let summary = SkillRunSummary {
        dataset: dataset.into(),
        steps,
        wall_seconds: wall,
        steps_per_second: steps as f64 / wall,
        train_windows: windows.train_len(),
        holdout_windows: windows.holdout_len(),
        final_holdout_mse: last_holdout,
        best_holdout_mse: best,
        final_train_mse: last_train,
    };
    std::fs::write(run_dir.join("summary.json"), serde_json::to_vec_pretty(&summary).expect("a summary serialises"))
        .map_err(io("write", run_dir))?;
    Ok(summary)
}

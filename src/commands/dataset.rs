//! `sisl dataset`: resolves the noise model and budget from preset and flags, collects with a progress bar, writes the .npz atomically.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use sisl_config::Config;
use sisl_config::cli::bad_input;
use sisl_core::atomic_file::AtomicFile;
use sisl_envs::dataset::{CollectionStats, GenerateOptions, OfflineDataset, generate};
use sisl_envs::{LoadedWorld, NoiseModel};

use crate::cli::DatasetArgs;

/// The flags and the config's preset resolved into what to collect.
fn resolve(args: &DatasetArgs, config: &Config) -> anyhow::Result<GenerateOptions> {
    let preset = match &args.preset {
        None => None,
        Some(name) => Some(config.dataset.presets.get(name).ok_or_else(|| {
            let known: Vec<&str> = config.dataset.presets.keys().map(String::as_str).collect();
            bad_input(format!("unknown preset '{name}' in {} (known: {})", config.path.display(), known.join(", ")))
        })?),
    };
    let noise = match (args.noise, args.inject, args.expert_prefix, &args.preset, preset) {
        (Some(sigma), _, _, _, _) => {
            NoiseModel::gaussian(sigma).map_err(|_| bad_input(format!("--noise must be a number >= 0, got {sigma}")))?
        }
        (None, Some(p), _, _, _) => {
            NoiseModel::inject(p).map_err(|_| bad_input(format!("--inject must be a probability in [0, 1], got {p}")))?
        }
        (None, None, Some(sigma), _, _) => {
            NoiseModel::expert_prefix(sigma).map_err(|_| bad_input(format!("--expert-prefix must be a number >= 0, got {sigma}")))?
        }
        (None, None, None, Some(name), Some(preset)) => preset.noise_model(name).map_err(bad_input)?,
        _ => return Err(bad_input("choose the noise: --preset NAME, --noise SIGMA, --inject P or --expert-prefix SIGMA")),
    };
    let transitions =
        args.transitions.or(preset.and_then(|p| p.transitions_of(config.dataset.transitions))).unwrap_or(config.dataset.transitions);
    if transitions == 0 {
        return Err(bad_input("--transitions must be at least 1"));
    }
    let threads = match args.threads {
        Some(0) => return Err(bad_input("--threads must be at least 1")),
        Some(t) => t,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    Ok(GenerateOptions { noise, transitions, seed: args.seed.unwrap_or(config.dataset.seed), threads })
}

/// Collects a dataset on a worker thread while a progress bar shows the transitions.
pub fn collect_with_progress(world: &LoadedWorld, opts: &GenerateOptions) -> anyhow::Result<(OfflineDataset, CollectionStats)> {
    let bar = ProgressBar::new(opts.transitions as u64).with_style(
        ProgressStyle::with_template("{spinner} [{bar:32}] {human_pos}/{human_len} transitions  {per_sec}  eta {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    let done = AtomicUsize::new(0);
    let result = std::thread::scope(|scope| {
        let worker = scope.spawn(|| generate(world, opts, &done));
        while !worker.is_finished() {
            bar.set_position(done.load(Ordering::Relaxed) as u64);
            std::thread::sleep(Duration::from_millis(50));
        }
        worker.join().expect("the collection thread panicked")
    })
    .context("collecting the dataset")?;
    bar.finish_and_clear();
    Ok(result)
}

pub fn run(args: DatasetArgs) -> anyhow::Result<()> {
    let config = Config::load(&args.config).map_err(bad_input)?;
    let opts = resolve(&args, &config)?;
    let world = config.world.load(&config.base_dir).map_err(|e| bad_input(format!("config {}: {e}", config.path.display())))?;
    let out = AtomicFile::create(&args.out).map_err(bad_input)?;

    eprintln!(
        "collecting {} transitions of {} with {} noise, seed {}, {} threads",
        opts.transitions,
        world.name(),
        opts.noise.label(),
        opts.seed,
        opts.threads
    );
    let started = Instant::now();
    let (dataset, stats) = collect_with_progress(&world, &opts)?;
    let collected = started.elapsed();
    dataset.write_into(out, &args.out).context("writing the dataset")?;
    println!(
        "wrote {}: {} transitions, {} episodes ({} cut by the budget), oracle success {:.1}% over {} finished episodes, mean return {:.2}, mean length {:.1} steps; collected in {:.2} s, total {:.2} s",
        args.out.display(),
        dataset.len(),
        stats.episodes,
        stats.budget_cut,
        100.0 * stats.success_rate,
        stats.successes + stats.timeouts,
        stats.mean_return,
        stats.mean_episode_length,
        collected.as_secs_f64(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

//! `sisl experiment`: the grid of runs behind a Table-1-style comparison (algorithms × datasets × seeds), run one after another in one directory, sharing cached datasets and skills, resumable; then the report.

use sisl_config::cli::bad_input;
use sisl_config::run_dir::{Pass, RunDir};
use sisl_config::{Algo, Config};

use super::{report, run};
use crate::cli::{ExperimentArgs, RunArgs};
use crate::grid::run_dir;

/// The overrides that make one dataset of the grid: a preset of the config (its `presets_file`:
/// `expert`, `0.3`, `medium`, `inject-0.5`, `expert-10`, …), else `expert` as σ = 0 or a Gaussian σ.
fn dataset_overrides(label: &str, config: &Config) -> anyhow::Result<Vec<String>> {
    if let Some(preset) = config.dataset.presets.get(label) {
        return preset.overrides(label, config.dataset.transitions).map_err(bad_input);
    }
    if label == "expert" {
        return Ok(vec!["dataset.noise=0.0".into()]);
    }
    match label.parse::<f64>() {
        Ok(sigma) if sigma.is_finite() && sigma >= 0.0 => Ok(vec![format!("dataset.noise={sigma}")]),
        _ => {
            let known: Vec<&str> = config.dataset.presets.keys().map(String::as_str).collect();
            Err(bad_input(format!(
                "--datasets: `{label}` is neither a dataset preset of {} (known: {}) nor a noise σ such as 1.5",
                config.path.display(),
                if known.is_empty() { "none".into() } else { known.join(", ") }
            )))
        }
    }
}

pub fn run_experiment(args: ExperimentArgs) -> anyhow::Result<()> {
    for a in &args.algos {
        Algo::parse(a).map_err(|e| bad_input(format!("--algos: {e}")))?;
    }
    let config = Config::load_with_overrides(&args.config, &args.set).map_err(bad_input)?;
    let datasets: Vec<(String, Vec<String>)> =
        args.datasets.iter().map(|d| Ok((d.clone(), dataset_overrides(d, &config)?))).collect::<anyhow::Result<_>>()?;
    if args.algos.is_empty() || datasets.is_empty() || args.seeds.is_empty() {
        return Err(bad_input("--algos, --datasets and --seeds each need at least one value"));
    }
    std::fs::create_dir_all(&args.out)?;
    let total = args.algos.len() * datasets.len() * args.seeds.len();
    let mut k = 0;
    // Dataset-major, so each dataset's data and skills are made once and reused by every algorithm and
    // seed; then seed-major, so an interrupted grid holds every algorithm for its first seeds.
    for (label, overrides) in &datasets {
        for &seed in &args.seeds {
            for algo in &args.algos {
                k += 1;
                let dir = run_dir(&args.out, label, algo, seed);
                if RunDir::new(&dir).summary(Pass::Run).exists() {
                    eprintln!("experiment: [{k}/{total}] {algo} on {label}, seed {seed}: done before, kept ({})", dir.display());
                    continue;
                }
                if dir.exists() {
                    // A run that did not finish (interrupted grid): start it over.
                    std::fs::remove_dir_all(&dir)?;
                }
                eprintln!("experiment: [{k}/{total}] {algo} on {label}, seed {seed} → {}", dir.display());
                // The grid's dataset last: its noise model and size win over the flags' (a preset's
                // fraction is of the size the flags give).
                let mut set = args.set.clone();
                set.extend(overrides.iter().cloned());
                run::run(RunArgs {
                    config: Some(args.config.clone()),
                    resume: None,
                    algo: Some(algo.clone()),
                    actors: args.actors,
                    seed: Some(seed),
                    out: Some(dir),
                    set,
                    cache: args.cache.clone(),
                    trace: None,
                    prepare_only: None,
                })?;
            }
        }
    }
    report::write_report(&args.out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dataset_labels_are_the_configs_presets_or_a_sigma() {
        let configs = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
        let small = Config::load(&configs.join("kitchen-small.toml")).unwrap();
        let labels = |l: &str| dataset_overrides(l, &small).unwrap();
        assert_eq!(labels("expert"), vec!["dataset.noise=0.05"], "the kitchen's expert is the authors' σ 0.05");
        assert_eq!(labels("medium"), vec!["dataset.expert_prefix=0.05"]);
        assert_eq!(labels("inject-0.5"), vec!["dataset.inject=0.5"]);
        assert_eq!(labels("expert-10"), vec!["dataset.noise=0.05", "dataset.transitions=20000"], "10 % of the small config's 200K");
        assert_eq!(labels("0.25"), vec!["dataset.noise=0.25"], "a σ that is no preset");
        let err = dataset_overrides("noisy", &small).unwrap_err().to_string();
        assert!(err.contains("`noisy` is neither a dataset preset") && err.contains("medium"), "{err}");
        assert!(dataset_overrides("-1", &small).is_err());
    }
}

//! `sisl experiment`: the grid of runs behind a Table-1-style comparison (algorithms × datasets × seeds, × swept config values), run one after another in one directory, sharing cached datasets and skills, resumable; then the report.

use sisl_config::cli::bad_input;
use sisl_config::run_dir::{Pass, RunDir};
use sisl_config::{Algo, Config};

use super::{report, run};
use crate::cli::{ExperimentArgs, RunArgs};
use crate::grid::run_dir;
use crate::{study, sweep};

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

/// The flags with a `--study`'s grid beneath them: its algorithms and datasets where the flags give
/// none, its overrides before the flags', its sweeps but those of a key the flags sweep.
fn with_study(mut args: ExperimentArgs) -> anyhow::Result<ExperimentArgs> {
    let Some(name) = args.study.clone() else { return Ok(args) };
    let config = Config::load(&args.config).map_err(bad_input)?;
    let study = study::load(config.studies_file.as_deref(), &name, &args.config).map_err(bad_input)?;
    eprintln!("experiment: study {name}: {}", study.about);
    if args.algos.is_empty() {
        args.algos = study.algos;
    }
    if args.datasets.is_empty() {
        args.datasets = study.datasets;
    }
    let flagged: Vec<&str> = args.sweep.iter().map(|s| sweep::key_of(s)).collect();
    let mut sweep: Vec<String> = study.sweep.into_iter().filter(|s| !flagged.contains(&sweep::key_of(s))).collect();
    sweep.append(&mut args.sweep);
    args.sweep = sweep;
    args.set = study.set.into_iter().chain(args.set).collect();
    Ok(args)
}

pub fn run_experiment(args: ExperimentArgs) -> anyhow::Result<()> {
    let args = with_study(args)?;
    for a in &args.algos {
        Algo::parse(a).map_err(|e| bad_input(format!("--algos: {e}")))?;
    }
    let config = Config::load_with_overrides(&args.config, &args.set).map_err(bad_input)?;
    let datasets: Vec<(String, Vec<String>)> =
        args.datasets.iter().map(|d| Ok((d.clone(), dataset_overrides(d, &config)?))).collect::<anyhow::Result<_>>()?;
    if args.algos.is_empty() || datasets.is_empty() || args.seeds.is_empty() {
        return Err(bad_input("--algos, --datasets and --seeds each need at least one value"));
    }
    let cells = sweep::cells(&args.sweep).map_err(bad_input)?;
    // Every cell's config is checked before the first run: a bad key or value stops the grid at once.
    let set_of = |cell: &sweep::Cell, dataset: &[String]| {
        // The flags, then the swept values, then the grid's dataset: its noise model and size win (a
        // preset's fraction is of the size the flags and the cell give).
        args.set.iter().chain(&cell.overrides).chain(dataset).cloned().collect::<Vec<_>>()
    };
    for cell in cells.iter().filter(|c| !c.name.is_empty()) {
        for (label, overrides) in &datasets {
            Config::load_with_overrides(&args.config, &set_of(cell, overrides))
                .map_err(|e| bad_input(format!("--sweep cell {} on {label}: {e}", cell.name)))?;
        }
    }
    std::fs::create_dir_all(&args.out)?;
    let total = args.algos.len() * datasets.len() * args.seeds.len() * cells.len();
    let mut k = 0;
    // Dataset-major, so each dataset's data and skills are made once and reused by every algorithm and
    // seed; then seed-major, so an interrupted grid holds every algorithm and cell for its first seeds.
    for (label, overrides) in &datasets {
        for &seed in &args.seeds {
            for algo in &args.algos {
                for cell in &cells {
                    k += 1;
                    let column = sweep::column(algo, cell);
                    let dir = run_dir(&args.out, label, &column, seed);
                    if RunDir::new(&dir).summary(Pass::Run).exists() {
                        eprintln!("experiment: [{k}/{total}] {column} on {label}, seed {seed}: done before, kept ({})", dir.display());
                        continue;
                    }
                    if dir.exists() {
                        // A run that did not finish (interrupted grid): start it over.
                        std::fs::remove_dir_all(&dir)?;
                    }
                    eprintln!("experiment: [{k}/{total}] {column} on {label}, seed {seed} → {}", dir.display());
                    run::run(RunArgs {
                        config: Some(args.config.clone()),
                        resume: None,
                        algo: Some(algo.clone()),
                        actors: args.actors,
                        seed: Some(seed),
                        out: Some(dir),
                        set: set_of(cell, overrides),
                        cache: args.cache.clone(),
                        trace: None,
                        prepare_only: None,
                    })?;
                }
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

//! `sisl experiment`: the grid of runs behind a Table-1-style comparison (algorithms × datasets × seeds), run one after another in one directory, sharing cached datasets and skills, resumable; then the report.

use sisl_config::Algo;
use sisl_config::cli::bad_input;
use sisl_config::run_dir::{Pass, RunDir};

use super::{report, run};
use crate::cli::{ExperimentArgs, RunArgs};
use crate::grid::run_dir;

/// One dataset of the grid: `expert` (σ = 0) or a Gaussian action-noise σ (Table 1's rows).
fn dataset_overrides(label: &str) -> anyhow::Result<Vec<String>> {
    if label == "expert" {
        return Ok(vec!["dataset.noise=0.0".into()]);
    }
    let sigma: f64 = label.parse().map_err(|_| bad_input(format!("--datasets: `{label}` is not `expert` or a noise σ such as 1.5")))?;
    Ok(vec![format!("dataset.noise={sigma}")])
}

pub fn run_experiment(args: ExperimentArgs) -> anyhow::Result<()> {
    for a in &args.algos {
        Algo::parse(a).map_err(|e| bad_input(format!("--algos: {e}")))?;
    }
    let datasets: Vec<(String, Vec<String>)> =
        args.datasets.iter().map(|d| Ok((d.clone(), dataset_overrides(d)?))).collect::<anyhow::Result<_>>()?;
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
                let mut set = overrides.clone();
                set.extend(args.set.iter().cloned());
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
    fn dataset_labels() {
        assert_eq!(dataset_overrides("expert").unwrap(), vec!["dataset.noise=0.0"]);
        assert_eq!(dataset_overrides("1.5").unwrap(), vec!["dataset.noise=1.5"]);
        assert!(dataset_overrides("noisy").unwrap_err().to_string().contains("not `expert`"));
    }
}

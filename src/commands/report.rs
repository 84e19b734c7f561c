//! `sisl report DIR`: reads an experiment directory (`DATASET/ALGO/seedS/` runs) and writes `table.md` (final test return mean ± std over seeds, laid out like the paper's Table 1, the paper's numbers for the runs' world beside), learning curves per dataset, SISL's β per dataset and the compute per phase.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use sisl_config::Algo;
use sisl_config::cli::bad_input;
use sisl_config::metrics_csv::read_labeled;
use sisl_config::run_dir::{Pass, RunDir};

use super::report_compare::{Pair, write_comparison};
use super::report_compute::{Compute, read_compute, write_compute};
use super::report_paper::{paper, world_label};
use super::report_reward::write_reward_model;
use crate::grid::NO_DATA;
use crate::plot::curves::iteration_curves;
use crate::stats::mean_std;
use crate::sweep::{compare_cells, split_column};

/// One finished run of the grid.
#[derive(Clone)]
struct RunResult {
    /// The run directory's name (`seedS`).
    seed: String,
    /// The world of its config (`maze2d` where the config does not say).
    world: String,
    final_return: f64,
    /// The final policies' mean return over `meta_test.eval_episodes` episodes per test task
    /// (`final_eval_return`; absent in runs without the evaluation).
    eval_return: Option<f64>,
    /// The same episodes at each skill's mean (`final_eval_mean_return`, `meta_test.deterministic_eval`).
    eval_mean_return: Option<f64>,
    /// Meta-test return per fine-tuning iteration.
    test: Vec<f64>,
    /// Meta-training return of π_h per iteration (and π_imp's, NaN outside SISL).
    train: Vec<(f64, f64)>,
    /// β per iteration (SISL), from `skills-online.csv`.
    beta: Vec<(f64, f64)>,
    /// Wall and CPU seconds per phase.
    compute: Compute,
    /// R̂'s mean held-out MSE over meta-training (SISL; NaN without).
    reward_heldout: f64,
}

fn read_run(dir: &Path) -> anyhow::Result<Option<RunResult>> {
    let run = RunDir::new(dir);
    let Ok(summary) = std::fs::read(run.summary(Pass::Run)) else { return Ok(None) };
    let summary: serde_json::Value =
        serde_json::from_slice(&summary).map_err(|e| bad_input(format!("{}: {e}", run.summary(Pass::Run).display())))?;
    let final_return =
        summary["final_test_return"].as_f64().ok_or_else(|| bad_input(format!("{}: no final_test_return", dir.display())))?;
    let eval_return = summary["final_eval_return"].as_f64();
    let eval_mean_return = summary["final_eval_mean_return"].as_f64();
    let metrics = read_labeled(&run.metrics(Pass::Run))?;
    let test = metrics.series("test", "return");
    let train = metrics.series("train", "return").into_iter().zip(metrics.series("train", "return_imp")).collect();
    let beta = std::fs::read_to_string(run.skills_online())
        .map(|t| {
            t.lines()
                .skip(1)
                .filter_map(|l| {
                    let c: Vec<f64> = l.split(',').map(|v| v.parse().unwrap_or(f64::NAN)).collect();
                    (c.len() > 2).then(|| (c[0], c[2]))
                })
                .collect()
        })
        .unwrap_or_default();
    let seed = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let world = std::fs::read_to_string(dir.join("config.toml"))
        .ok()
        .and_then(|t| t.parse::<toml::Table>().ok())
        .and_then(|t| t.get("world").and_then(|w| w.as_str()).map(str::to_string))
        .unwrap_or_else(|| "maze2d".into());
    let compute = read_compute(dir, &metrics);
    let heldout: Vec<f64> = metrics.series("train", "reward_heldout_mse").into_iter().filter(|v| v.is_finite()).collect();
    let reward_heldout = if heldout.is_empty() { f64::NAN } else { heldout.iter().sum::<f64>() / heldout.len() as f64 };
    Ok(Some(RunResult { seed, world, final_return, eval_return, eval_mean_return, test, train, beta, compute, reward_heldout }))
}

/// Mean over runs of series `f`, position by position (as long as the shortest run).
fn mean_series(runs: &[RunResult], f: impl Fn(&RunResult) -> Vec<f64>) -> Vec<f64> {
    let all: Vec<Vec<f64>> = runs.iter().map(f).collect();
    let len = all.iter().map(Vec::len).min().unwrap_or(0);
    (0..len).map(|i| all.iter().map(|s| s[i]).sum::<f64>() / all.len() as f64).collect()
}

fn sorted_dirs(dir: &Path) -> anyhow::Result<Vec<(String, std::path::PathBuf)>> {
    let mut out: Vec<(String, std::path::PathBuf)> = std::fs::read_dir(dir)?
        .flatten()
        .filter(|e| e.path().is_dir())
        .map(|e| (e.file_name().to_string_lossy().into_owned(), e.path()))
        .filter(|(n, _)| !n.starts_with('.') && n != "plots")
        .collect();
    out.sort();
    Ok(out)
}

/// Writes `table.md` and `plots/` for the experiment in `dir`.
pub fn write_report(dir: &Path) -> anyhow::Result<()> {
    if !dir.is_dir() {
        return Err(bad_input(format!("{} is not an experiment directory", dir.display())));
    }
    // dataset → algo → finished runs
    let mut grid: BTreeMap<String, BTreeMap<String, Vec<RunResult>>> = BTreeMap::new();
    for (dataset, ddir) in sorted_dirs(dir)? {
        for (algo, adir) in sorted_dirs(&ddir)? {
            for (_, sdir) in sorted_dirs(&adir)?.into_iter().filter(|(n, _)| n.starts_with("seed")) {
                if let Some(r) = read_run(&sdir)? {
                    grid.entry(dataset.clone()).or_default().entry(algo.clone()).or_default().push(r);
                }
            }
        }
    }
    if grid.is_empty() {
        return Err(bad_input(format!("{} holds no finished run (DATASET/ALGO/seedS/summary.json)", dir.display())));
    }
    // Runs without offline data (SAC) belong to every dataset's row, as in the paper's Table 1; alone, they get their own.
    if grid.len() > 1
        && let Some(no_data) = grid.remove(NO_DATA)
    {
        for by_algo in grid.values_mut() {
            by_algo.extend(no_data.iter().map(|(a, runs)| (a.clone(), runs.clone())));
        }
    }
    // Table 1's order: expert first, then by σ.
    let mut datasets: Vec<&String> = grid.keys().collect();
    datasets.sort_by(|a, b| {
        let key = |d: &str| if d == "expert" { -1.0 } else { d.parse::<f64>().unwrap_or(f64::MAX) };
        key(a).total_cmp(&key(b))
    });
    let mut algos: Vec<String> =
        grid.values().flat_map(|a| a.keys().cloned()).collect::<std::collections::BTreeSet<_>>().into_iter().collect();
    // Table 1's column order (unknown names go last), a sweep's cells by their values.
    let order = |a: &String| {
        let (algo, cell) = split_column(a);
        (Algo::ALL.iter().position(|t| t.name() == algo).unwrap_or(Algo::ALL.len()), cell.to_string())
    };
    algos.sort_by(|a, b| {
        let ((pa, ca), (pb, cb)) = (order(a), order(b));
        pa.cmp(&pb).then_with(|| compare_cells(&ca, &cb))
    });
    let mut table = String::from("# Final test return (mean ± std over seeds, n runs)\n\n");
    write_table(&mut table, &datasets, &algos, &grid, |r| Some(r.final_return), true);
    table.push_str("\nThe paper's numbers come from its own MuJoCo worlds and budgets; ours from the config in each run directory.\n");
    if grid.values().flat_map(|a| a.values()).flatten().any(|r| r.eval_return.is_some()) {
        table.push_str("\n# Final policies evaluated (mean ± std over seeds, n runs)\n\n");
        table.push_str(
            "Each run's final per-task policies, `meta_test.eval_episodes` more episodes per test task with no updates \
             (the last fine-tuning iteration has one per task): the same quantity as the first table from more episodes.\n\n",
        );
        write_table(&mut table, &datasets, &algos, &grid, |r| r.eval_return, true);
    }
    if grid.values().flat_map(|a| a.values()).flatten().any(|r| r.eval_mean_return.is_some()) {
        table.push_str("\n# Final policies evaluated at each skill's mean (mean ± std over seeds, n runs)\n\n");
        table.push_str(
            "The same episodes with π_h's mean skill instead of a sampled one (`meta_test.deterministic_eval`): how the \
             authors' release scores meta-test.\n\n",
        );
        write_table(&mut table, &datasets, &algos, &grid, |r| r.eval_mean_return, true);
    }
    table.push_str("\n# Mean test return over all fine-tuning iterations (mean ± std over seeds, n runs)\n\n");
    table.push_str("Binary successes on a few test goals make the last iteration alone noisy; this is every iteration's.\n\n");
    write_table(&mut table, &datasets, &algos, &grid, |r| Some(mean_test(r)), false);
    write_comparison(&mut table, &datasets, &algos, "sisl", |dataset, other| {
        let by_algo = &grid[dataset];
        let (ours, theirs) = (by_algo.get("sisl").filter(|r| !r.is_empty())?, by_algo.get(other).filter(|r| !r.is_empty())?);
        let all = |f: fn(&RunResult) -> Option<f64>| ours.iter().chain(theirs).all(|r| f(r).is_some());
        let (label, value): (_, fn(&RunResult) -> f64) = if all(|r| r.eval_mean_return) {
            ("final evaluation at the mean skill", |r| r.eval_mean_return.unwrap_or(f64::NAN))
        } else if all(|r| r.eval_return) {
            ("final evaluation", |r| r.eval_return.unwrap_or(f64::NAN))
        } else {
            ("final test return", |r| r.final_return)
        };
        Some(Pair { label, ours: ours.iter().map(value).collect(), theirs: theirs.iter().map(value).collect() })
    });
    write_runs(&mut table, &datasets, &algos, &grid);
    let compute = grid
        .iter()
        .map(|(d, by)| (d.clone(), by.iter().map(|(a, runs)| (a.clone(), runs.iter().map(|r| r.compute).collect())).collect()))
        .collect();
    write_compute(&mut table, &datasets, &algos, &compute);
    let heldout = grid
        .iter()
        .map(|(d, by)| {
            (
                d.clone(),
                (
                    world_of(&grid, d).to_string(),
                    by.iter().map(|(a, runs)| (a.clone(), runs.iter().map(|r| r.reward_heldout).collect())).collect(),
                ),
            )
        })
        .collect();
    write_reward_model(&mut table, &datasets, &algos, &heldout);
    std::fs::write(dir.join("table.md"), &table)?;

    let plots = dir.join("plots");
    std::fs::create_dir_all(&plots)?;
    for (dataset, by_algo) in &grid {
        // Meta-test curves: one column per algorithm, rows = fine-tuning iterations.
        let names: Vec<String> = by_algo.keys().cloned().collect();
        let series: Vec<Vec<f64>> = by_algo.values().map(|runs| mean_series(runs, |r| r.test.clone())).collect();
        iteration_curves(
            &plots.join(format!("meta-test-{dataset}.png")),
            &format!("meta-test return, {dataset} data (mean over seeds)"),
            "return",
            &names,
            &series,
        )?;
        let mut names = Vec::new();
        let mut series = Vec::new();
        for (algo, runs) in by_algo.iter().filter(|(_, runs)| runs.iter().any(|r| !r.train.is_empty())) {
            names.push(format!("{algo} (π_h)"));
            series.push(mean_series(runs, |r| r.train.iter().map(|p| p.0).collect()));
            if algo == "sisl" {
                names.push("sisl (π_imp)".into());
                series.push(mean_series(runs, |r| r.train.iter().map(|p| p.1).collect()));
            }
        }
        iteration_curves(
            &plots.join(format!("meta-train-{dataset}.png")),
            &format!("meta-training return, {dataset} data"),
            "return",
            &names,
            &series,
        )?;
    }
    let betas: Vec<(String, Vec<f64>)> = grid
        .iter()
        .filter_map(|(d, a)| a.get("sisl").map(|runs| (d.clone(), mean_series(runs, |r| r.beta.iter().map(|p| p.1).collect()))))
        .filter(|(_, s)| !s.is_empty())
        .collect();
    if !betas.is_empty() {
        let (names, series): (Vec<String>, Vec<Vec<f64>>) = betas.into_iter().map(|(d, s)| (format!("β, {d}"), s)).unzip();
        iteration_curves(&plots.join("beta.png"), "SISL's buffer mixing weight β", "β", &names, &series)?;
    }
    print!("{table}");
    eprintln!("report: {} and {}", dir.join("table.md").display(), plots.display());
    Ok(())
}

/// One row per dataset, one column per algorithm: mean ± std over the runs that have a `value`,
/// and with `paper` the paper's final test returns beside.
fn write_table(
    table: &mut String,
    datasets: &[&String],
    algos: &[String],
    grid: &BTreeMap<String, BTreeMap<String, Vec<RunResult>>>,
    value: impl Fn(&RunResult) -> Option<f64>,
    paper_column: bool,
) {
    // No paper column where the paper has none of these cells (a sweep's columns, say).
    let paper_column = paper_column && datasets.iter().any(|d| algos.iter().any(|a| paper(world_of(grid, d), a, d).is_some()));
    let paper_head = if paper_column { format!(" paper: {} |", algos.join(" / ")) } else { String::new() };
    let _ = writeln!(table, "| dataset | {} |{paper_head}", algos.join(" | "));
    let _ = writeln!(table, "|---|{}{}", "---|".repeat(algos.len()), if paper_column { "---|" } else { "" });
    for dataset in datasets {
        let by_algo = &grid[*dataset];
        let world = world_of(grid, dataset);
        let cells: Vec<String> = algos
            .iter()
            .map(|a| {
                let values: Vec<f64> = by_algo.get(a).map(|runs| runs.iter().filter_map(&value).collect()).unwrap_or_default();
                if values.is_empty() {
                    return "—".into();
                }
                let (m, s) = mean_std(&values);
                format!("{m:.2} ± {s:.2} ({})", values.len())
            })
            .collect();
        let paper = if paper_column {
            let v: Vec<String> = algos.iter().map(|a| paper(world, a, dataset).map_or("—".into(), |v| format!("{v:.2}"))).collect();
            format!(" {} |", v.join(" / "))
        } else {
            String::new()
        };
        let name = world_label(world);
        let label = match dataset.as_str() {
            "expert" => format!("{name} (expert)"),
            NO_DATA => format!("{name} (no offline data)"),
            sigma if sigma.parse::<f64>().is_ok() => format!("{name} (σ = {sigma})"),
            other => format!("{name} ({other})"),
        };
        let _ = writeln!(table, "| {label} | {} |{paper}", cells.join(" | "));
    }
}

/// The world of a dataset's runs (`maze2d` where none says).
fn world_of<'a>(grid: &'a BTreeMap<String, BTreeMap<String, Vec<RunResult>>>, dataset: &str) -> &'a str {
    grid[dataset].values().flatten().next().map_or("maze2d", |r| r.world.as_str())
}

/// The mean test return over a run's fine-tuning iterations.
fn mean_test(r: &RunResult) -> f64 {
    r.test.iter().sum::<f64>() / r.test.len().max(1) as f64
}

/// Every finished run on its own line, for grids of a few seeds.
fn write_runs(table: &mut String, datasets: &[&String], algos: &[String], grid: &BTreeMap<String, BTreeMap<String, Vec<RunResult>>>) {
    table.push_str(
        "\n# Every run\n\n| dataset | algorithm | run | final test return | final evaluation | at the mean skill | mean over fine-tuning |\n|---|---|---|---|---|---|---|\n",
    );
    for dataset in datasets {
        for algo in algos {
            for r in grid[*dataset].get(algo).into_iter().flatten() {
                let show = |v: Option<f64>| v.map_or("—".into(), |v| format!("{v:.3}"));
                let (eval, mean) = (show(r.eval_return), show(r.eval_mean_return));
                let _ =
                    writeln!(table, "| {dataset} | {algo} | {} | {:.2} | {eval} | {mean} | {:.3} |", r.seed, r.final_return, mean_test(r));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fake_run(dir: &Path, final_return: f64) {
        fake_run_with(dir, final_return, "null");
    }

    fn fake_run_with(dir: &Path, final_return: f64, eval: &str) {
        fake_run_evaluated(dir, final_return, eval, "null");
    }

    fn fake_run_evaluated(dir: &Path, final_return: f64, eval: &str, eval_mean: &str) {
        std::fs::create_dir_all(dir).unwrap();
        let summary =
            format!("{{\"final_test_return\": {final_return}, \"final_eval_return\": {eval}, \"final_eval_mean_return\": {eval_mean}}}");
        std::fs::write(dir.join("summary.json"), summary).unwrap();
        std::fs::write(dir.join("metrics.csv"), format!("phase,iteration,return\ntest,1,0\ntest,2,{final_return}\n")).unwrap();
    }

    #[test]
    fn runs_without_offline_data_fill_every_dataset_row() {
        let tmp = tempfile::tempdir().unwrap();
        fake_run(&tmp.path().join("1.5/simpl/seed0"), 0.5);
        fake_run(&tmp.path().join("1.0/simpl/seed0"), 0.7);
        fake_run(&tmp.path().join("no-data/sac/seed0"), 0.1);
        fake_run(&tmp.path().join("no-data/sac/seed1"), 0.3);
        write_report(tmp.path()).unwrap();
        let table = std::fs::read_to_string(tmp.path().join("table.md")).unwrap();
        assert!(table.contains("| dataset | sac | simpl | paper: sac / simpl |"), "{table}");
        assert!(table.contains("| Maze2D (σ = 1.0) | 0.20 ± 0.14 (2) | 0.70 ± 0.00 (1) | 0.20 / 0.87 |"), "{table}");
        assert!(table.contains("| Maze2D (σ = 1.5) | 0.20 ± 0.14 (2) | 0.50 ± 0.00 (1) | 0.20 / 0.68 |"), "{table}");
        assert!(!table.contains("no offline data"), "{table}");
        // No run was evaluated: no evaluation table.
        assert!(!table.contains("Final policies evaluated"), "{table}");
        // The second table: the mean over each run's fine-tuning iterations (0 then the final
        // return here: half of it), without the paper's column.
        let (_, second) = table.split_once("# Mean test return over all fine-tuning iterations").unwrap();
        assert!(second.contains("| Maze2D (σ = 1.0) | 0.10 ± 0.07 (2) | 0.35 ± 0.00 (1) |\n"), "{second}");
        // Alone, they get their own row.
        let alone = tempfile::tempdir().unwrap();
        fake_run(&alone.path().join("no-data/sac-rnd/seed0"), 0.4);
        write_report(alone.path()).unwrap();
        let table = std::fs::read_to_string(alone.path().join("table.md")).unwrap();
        assert!(table.contains("| Maze2D (no offline data) | 0.40 ± 0.00 (1) | 0.35 |"), "{table}");
    }

    #[test]
    fn the_evaluation_table_counts_only_evaluated_runs() {
        let tmp = tempfile::tempdir().unwrap();
        fake_run_with(&tmp.path().join("1.5/sisl/seed0"), 0.1, "0.25");
        fake_run_with(&tmp.path().join("1.5/sisl/seed1"), 0.0, "0.35");
        fake_run(&tmp.path().join("1.5/sisl/seed2"), 0.2);
        fake_run(&tmp.path().join("1.5/simpl/seed0"), 0.3);
        write_report(tmp.path()).unwrap();
        let table = std::fs::read_to_string(tmp.path().join("table.md")).unwrap();
        let (first, rest) = table.split_once("# Final policies evaluated").expect("an evaluation table");
        assert!(first.contains("| Maze2D (σ = 1.5) | 0.30 ± 0.00 (1) | 0.10 ± 0.10 (3) | 0.68 / 0.99 |"), "{first}");
        let (eval, rest) = rest.split_once("# Mean test return").unwrap();
        assert!(eval.contains("| Maze2D (σ = 1.5) | — | 0.30 ± 0.07 (2) | 0.68 / 0.99 |"), "{eval}");
        // Every run on its line, the unevaluated ones with a dash.
        let (_, runs) = rest.split_once("# Every run").unwrap();
        let (runs, compute) = runs.split_once("# Compute").expect("a compute table after the runs");
        assert!(compute.contains("| 1.5 | sisl | 3 |"), "{compute}");
        assert!(runs.contains("| 1.5 | sisl | seed1 | 0.00 | 0.350 | — | 0.000 |\n"), "{runs}");
        assert!(runs.contains("| 1.5 | sisl | seed2 | 0.20 | — | — | 0.100 |\n"), "{runs}");
        assert!(!table.contains("at each skill's mean"), "no run has a mean-skill evaluation: {table}");
        assert_eq!(runs.lines().filter(|l| l.starts_with("| 1.5 |")).count(), 4, "{runs}");
        // One SISL run has no evaluation, so SISL and SiMPL are compared on the final test return:
        // SiMPL's 0.3 against SISL's 0.1, 0.0, 0.2; every one of the 4 splits is at least as good for SISL.
        let (_, comparison) = table.split_once("# sisl against each method").expect("a comparison");
        assert!(
            comparison.contains("| 1.5 | simpl | final test return | 0.100 (3) | 0.300 (1) | -0.200 | 1.000 | 0.250 |\n"),
            "{comparison}"
        );
    }

    #[test]
    fn the_mean_skill_evaluation_gets_its_table_and_is_what_sisl_is_compared_on() {
        let tmp = tempfile::tempdir().unwrap();
        for (seed, mean) in [0.3, 0.5].iter().enumerate() {
            fake_run_evaluated(&tmp.path().join(format!("1.5/sisl/seed{seed}")), 0.1, "0.2", &mean.to_string());
        }
        fake_run_evaluated(&tmp.path().join("1.5/simpl/seed0"), 0.1, "0.2", "0.1");
        write_report(tmp.path()).unwrap();
        let table = std::fs::read_to_string(tmp.path().join("table.md")).unwrap();
        let (_, mean) = table.split_once("# Final policies evaluated at each skill's mean").expect("a mean-skill table");
        assert!(mean.contains("0.40 ± 0.14 (2)"), "{mean}");
        let (_, comparison) = table.split_once("# sisl against each method").unwrap();
        assert!(
            comparison.contains("| 1.5 | simpl | final evaluation at the mean skill | 0.400 (2) | 0.100 (1) | +0.300 |"),
            "{comparison}"
        );
        assert!(table.contains("| 1.5 | sisl | seed1 | 0.10 | 0.200 | 0.500 |"), "{table}");
    }

    #[test]
    fn sisl_is_compared_on_the_evaluation_when_every_run_has_one() {
        let tmp = tempfile::tempdir().unwrap();
        for (seed, eval) in [0.19, 0.01].iter().enumerate() {
            fake_run_with(&tmp.path().join(format!("1.5/sisl/seed{seed}")), 0.1, &eval.to_string());
        }
        for (seed, eval) in [0.04, 0.12, 0.04].iter().enumerate() {
            fake_run_with(&tmp.path().join(format!("1.5/simpl/seed{seed}")), 0.1, &eval.to_string());
        }
        // SAC was not evaluated: SISL against it on the final test return.
        fake_run(&tmp.path().join("no-data/sac/seed0"), 0.0);
        write_report(tmp.path()).unwrap();
        let table = std::fs::read_to_string(tmp.path().join("table.md")).unwrap();
        let (_, comparison) = table.split_once("# sisl against each method").expect("a comparison");
        // 4 of the C(5, 2) = 10 splits give SISL's group a sum of at least 0.20 (see report_compare's test).
        assert!(
            comparison.contains("| 1.5 | simpl | final evaluation | 0.100 (2) | 0.067 (3) | +0.033 | 0.400 | 0.100 |\n"),
            "{comparison}"
        );
        assert!(
            comparison.contains("| 1.5 | sac | final test return | 0.100 (2) | 0.000 (1) | +0.100 | 0.333 | 0.333 |\n"),
            "{comparison}"
        );
        // SAC comes first, as in Table 1's column order.
        assert!(comparison.find("| sac |").unwrap() < comparison.find("| simpl |").unwrap(), "{comparison}");
    }
}

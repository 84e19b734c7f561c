//! `sisl experiment` and `sisl report` on the smoke preset: the grid's run directories, the table, the curves, a resumed grid keeping finished runs, bad grid flags.

use std::path::Path;
use std::process::Output;

use crate::support::{config, run, stderr};

/// `sisl experiment` on the Maze2D smoke preset into `tmp/exp`, caching under `tmp/cache`, seed 0.
fn experiment(tmp: &Path, flags: &[&str]) -> Output {
    let (cfg, out, cache) = (config("maze2d-smoke.toml"), tmp.join("exp"), tmp.join("cache"));
    let mut args = vec!["experiment", cfg.to_str().unwrap(), "--seeds", "0", "--out", out.to_str().unwrap()];
    args.extend_from_slice(&["--cache", cache.to_str().unwrap()]);
    args.extend_from_slice(flags);
    run(&args)
}

#[test]
fn a_grid_runs_every_cell_reports_a_table_and_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("exp");
    let flags = ["--algos", "sisl,simpl,spirl,sac", "--datasets", "1.5"];
    let o = experiment(tmp.path(), &flags);
    assert!(o.status.success(), "{}", stderr(&o));
    for algo in ["spirl", "simpl", "sisl"] {
        assert!(out.join("1.5").join(algo).join("seed0/summary.json").exists(), "{algo} run missing");
    }
    // SAC uses no offline data: its runs serve every dataset.
    assert!(out.join("no-data/sac/seed0/summary.json").exists(), "sac run missing");
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    let row = table.lines().find(|l| l.starts_with("| Maze2D (σ = 1.5)")).expect("a σ = 1.5 row");
    // Four algorithms with one run each in Table 1's column order, then the paper's numbers in that order.
    assert!(table.contains("| dataset | sac | spirl | simpl | sisl | paper: sac / spirl / simpl / sisl |"), "{table}");
    assert_eq!(row.matches("(1)").count(), 4, "{row}");
    assert!(row.ends_with("| 0.20 / 0.81 / 0.68 / 0.99 |"), "{row}");
    for png in ["meta-test-1.5.png", "meta-train-1.5.png", "beta.png"] {
        assert!(out.join("plots").join(png).exists(), "{png} missing");
    }
    // The compute table from the runs' own records: every role's CPU over the run, SISL's overhead.
    let resources = std::fs::read_to_string(out.join("1.5/sisl/seed0/resources.csv")).unwrap();
    let cpu: f64 =
        resources.lines().nth(1).and_then(|l| l.strip_prefix("run,")).and_then(|l| l.rsplit(',').next()).unwrap().parse().unwrap();
    assert!(cpu > 1.0, "the roles' CPU seconds: {resources}");
    let (_, compute) = table.split_once("# Compute").expect("a compute table");
    let sisl = compute.lines().find(|l| l.starts_with("| 1.5 | sisl | 1 |")).expect("SISL's compute");
    assert!(sisl.ends_with(" % |") && !sisl.contains("| — | — |"), "measured phases and an overhead over SiMPL: {sisl}");
    // The refinement's CPU: the skill-trainer's own, SISL's only.
    let refine = |line: &str| line.split(" | ").nth(8).map(str::to_string).unwrap();
    assert!(refine(sisl).parse::<f64>().is_ok_and(|s| s > 0.0), "the skill-trainer's CPU: {sisl}");
    let simpl = compute.lines().find(|l| l.starts_with("| 1.5 | simpl | 1 |")).expect("SiMPL's compute");
    assert_eq!(refine(simpl), "—", "{simpl}");
    // R̂ scored on each iteration's new π_imp transitions before training on them (App. F.5).
    let (_, reward) = table.split_once("# Reward model (App. F.5)").expect("a reward-model table");
    let row = reward.lines().find(|l| l.starts_with("| 1.5 | ")).expect("a σ = 1.5 row");
    let mse: f64 = row.split(" | ").nth(1).and_then(|c| c.split(' ').next()).unwrap().parse().unwrap();
    assert!((0.0..1.0).contains(&mse), "{row}");
    // A rerun keeps finished runs instead of redoing them.
    let o = experiment(tmp.path(), &flags);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stderr(&o).matches("done before, kept").count(), 4, "{}", stderr(&o));
    // `sisl report` alone rewrites the same table.
    let o = run(&["report", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(out.join("table.md")).unwrap(), table);
}

#[test]
fn a_sweep_runs_one_column_per_value_and_reports_them_in_order() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("exp");
    let flags = ["--algos", "simpl", "--datasets", "1.5", "--sweep", "run.iterations=3,2"];
    let o = experiment(tmp.path(), &flags);
    assert!(o.status.success(), "{}", stderr(&o));
    for n in [2, 3] {
        let dir = out.join(format!("1.5/simpl@run.iterations={n}/seed0"));
        let cfg: toml::Table = std::fs::read_to_string(dir.join("config.toml")).unwrap().parse().unwrap();
        assert_eq!(cfg["run"]["iterations"].as_integer(), Some(n), "the cell's value is the run's");
        let metrics = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
        assert_eq!(metrics.lines().filter(|l| l.starts_with("train,")).count() as i64, n, "{metrics}");
    }
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    // The paper has no numbers for a sweep's cells: no paper column.
    assert!(table.contains("| dataset | simpl@run.iterations=2 | simpl@run.iterations=3 |\n"), "{table}");
    let o = experiment(tmp.path(), &flags);
    assert_eq!(stderr(&o).matches("done before, kept").count(), 2, "{}", stderr(&o));
}

#[test]
fn a_named_study_is_the_papers_grid_which_flags_narrow() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("exp");
    // The temperature study (SISL × four datasets × T ∈ {0.1, 0.5, 1.0, 2.0}) narrowed to one cell.
    let o = experiment(
        tmp.path(),
        &["--study", "temperature", "--datasets", "1.5", "--sweep", "sisl.temperature=0.25", "--set", "run.iterations=2"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("study temperature: Fig. 9b"), "{}", stderr(&o));
    let dir = out.join("1.5/sisl@sisl.temperature=0.25/seed0");
    let cfg: toml::Table = std::fs::read_to_string(dir.join("config.toml")).unwrap().parse().unwrap();
    assert_eq!(cfg["sisl"]["temperature"].as_float(), Some(0.25));
    assert_eq!(std::fs::read_dir(out.join("1.5")).unwrap().count(), 1, "the flag's sweep replaced the study's");
    let o = experiment(tmp.path(), &["--study", "nope"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--study nope: no such study in") && stderr(&o).contains("temperature"), "{}", stderr(&o));
}

#[test]
fn bad_grid_flags_get_one_line_and_exit_2() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("exp");
    for (flags, want) in [
        (&["--algos", "dreamer", "--datasets", "1.5"][..], "unknown algorithm 'dreamer'"),
        (&["--algos", "simpl", "--datasets", "noisy"], "`noisy` is neither a dataset preset of"),
        (&["--algos", "simpl", "--datasets", "1.5", "--sweep", "run.iterations=2,0"], "--sweep cell run.iterations=0 on 1.5:"),
        (&["--algos", "simpl", "--datasets", "1.5", "--sweep", "run.iterashuns=2"], "unknown field `iterashuns`"),
        (&["--algos", "simpl", "--datasets", "1.5", "--sweep", "run.iterations"], "--sweep run.iterations: expected KEY=V1,V2"),
    ] {
        let o = experiment(tmp.path(), flags);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(want), "{}", stderr(&o));
        assert!(!out.exists(), "nothing is made before the whole grid is checked");
    }
    let o = run(&["report", tmp.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("holds no finished run"), "{}", stderr(&o));
}

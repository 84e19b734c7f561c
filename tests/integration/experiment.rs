//! `sisl experiment` and `sisl report` on the smoke preset: the grid's run directories, the table, the curves, a resumed grid keeping finished runs, bad grid flags.

use crate::support::{config, run, stderr};

#[test]
fn a_grid_runs_every_cell_reports_a_table_and_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("exp");
    let cache = tmp.path().join("cache");
    let cfg = config("maze2d-smoke.toml");
    let args = [
        "experiment",
        cfg.to_str().unwrap(),
        "--algos",
        "sisl,simpl,spirl,sac",
        "--datasets",
        "1.5",
        "--seeds",
        "0",
        "--out",
        out.to_str().unwrap(),
        "--cache",
        cache.to_str().unwrap(),
    ];
    let o = run(&args);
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
    // A rerun keeps finished runs instead of redoing them.
    let o = run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stderr(&o).matches("done before, kept").count(), 4, "{}", stderr(&o));
    // `sisl report` alone rewrites the same table.
    let o = run(&["report", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(out.join("table.md")).unwrap(), table);
}

#[test]
fn bad_grid_flags_get_one_line_and_exit_2() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = config("maze2d-smoke.toml");
    let out = tmp.path().join("exp");
    for (flags, want) in [
        (["--algos", "dreamer", "--datasets", "1.5"], "unknown algorithm 'dreamer'"),
        (["--algos", "simpl", "--datasets", "noisy"], "`noisy` is neither a dataset preset of"),
    ] {
        let mut args = vec!["experiment", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()];
        args.extend(flags);
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(want), "{}", stderr(&o));
        assert!(!out.join("table.md").exists());
    }
    let o = run(&["report", tmp.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("holds no finished run"), "{}", stderr(&o));
}

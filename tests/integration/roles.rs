//! `sisl run --prepare-only` and `sisl role` (what each docker compose service runs) as plain processes: the learner counts the actors that connect, actor ids are claimed from free slots, the run completes like `sisl run`'s; bad role input.

use std::process::{Child, Stdio};

use crate::support::{assert_nothing_left, config, metrics_rows, run, sisl, stderr};

fn role(name: &str, pointer: &std::path::Path) -> Child {
    sisl().args(["role", name, pointer.to_str().unwrap()]).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap()
}

#[test]
fn roles_started_separately_run_a_prepared_run_to_the_end() {
    let tmp = tempfile::tempdir().unwrap();
    let pointer = tmp.path().join("current");
    let cache = tmp.path().join("cache");
    let run_dir = tmp.path().join("run");
    let cfg = config("maze2d-smoke.toml");
    let args = ["run", cfg.to_str().unwrap(), "--algo=", "--out", run_dir.to_str().unwrap(), "--cache", cache.to_str().unwrap()];
    let o = run(&[&args[..], &["--prepare-only", pointer.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&pointer).unwrap().trim(), std::fs::canonicalize(&run_dir).unwrap().to_str().unwrap());
    assert!(!run_dir.join("metrics.csv").exists(), "--prepare-only starts nothing");

    let mut others: Vec<Child> = ["skill-trainer", "actor", "actor", "actor"].iter().map(|r| role(r, &pointer)).collect();
    let learner = role("learner", &pointer).wait_with_output().unwrap();
    assert!(learner.status.success(), "{}", stderr(&learner));
    assert!(stderr(&learner).contains("learner: 3 actors connected"), "{}", stderr(&learner));
    let mut ids = Vec::new();
    for child in others.drain(..) {
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success(), "{}", stderr(&out));
        ids.extend(stderr(&out).lines().filter_map(|l| l.strip_prefix("sisl: actor-")).map(|l| l.split(' ').next().unwrap().to_string()));
    }
    ids.sort();
    assert_eq!(ids, ["0", "1", "2"], "each actor claimed its own id");
    assert_eq!(metrics_rows(&run_dir, "metrics.csv", "train").len(), 4);
    assert_eq!(metrics_rows(&run_dir, "metrics.csv", "test").len(), 3);
    assert!(run_dir.join("plots/meta-test.png").exists(), "the learner role plots the curves");
    assert_nothing_left(&run_dir);
}

#[test]
fn a_role_without_a_prepared_run_gets_one_line_and_exit_2() {
    let tmp = tempfile::tempdir().unwrap();
    let missing = tmp.path().join("current");
    let o = run(&["role", "learner", missing.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(stderr(&o).trim_end().lines().count(), 1, "{}", stderr(&o));
    assert!(stderr(&o).contains("--prepare-only"), "{}", stderr(&o));
    let o = run(&["role", "chef", tmp.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = run(&["role", "actor", tmp.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("run.json"), "{}", stderr(&o));
}

//! `sisl run --resume`: a learner SIGKILLed mid-run ends the run; resuming it from the learner checkpoint continues the iteration numbers with the collected buffers, and the run finishes like any other; runs that cannot resume are refused with one line.

use std::process::{Command, Stdio};

use crate::support::{assert_nothing_left, config, metrics_rows, processes_with, run, run_id, sisl, stderr, wait_for_rows};

#[test]
fn a_killed_learner_resumes_from_its_checkpoint_and_the_run_completes() {
    let tmp = tempfile::tempdir().unwrap();
    let (run_dir, cache) = (tmp.path().join("run"), tmp.path().join("cache"));
    let cfg = config("maze2d-smoke.toml");
    let child = sisl()
        .args(["run", cfg.to_str().unwrap(), "--set", "run.iterations=8", "--set", "run.checkpoint_every=2"])
        .args(["--out", run_dir.to_str().unwrap(), "--cache", cache.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_rows(&run_dir, 5);
    let needle = format!("--run {}", run_id(&run_dir));
    assert_eq!(processes_with(&needle).iter().filter(|c| c.contains("sisl-learner")).count(), 1);
    assert!(Command::new("pkill").args(["-KILL", "-f", &format!("sisl-learner .*{needle}")]).status().unwrap().success());
    let first = child.wait_with_output().unwrap();
    assert!(!first.status.success(), "a run whose learner died fails");
    assert!(stderr(&first).contains("continue it with `sisl run --resume"), "{}", stderr(&first));
    assert!(!run_dir.join("summary.json").exists());
    let state: serde_json::Value = serde_json::from_slice(&std::fs::read(run_dir.join("checkpoints/learner/state.json")).unwrap()).unwrap();
    let at = state["iteration"].as_u64().unwrap();
    assert!((4..=6).contains(&at), "the last checkpoint before the kill: {state}");
    assert!(run_dir.join("checkpoints/learner/buffers.bin").exists());

    let out = run(&["run", "--resume", run_dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("resuming"), "{}", stderr(&out));
    let log = std::fs::read_to_string(run_dir.join("resume.log")).unwrap();
    assert!(log.contains(&format!("learner: resuming after iteration {at}")), "{log}");
    // Every iteration once, in order: those up to the checkpoint from the first run, the rest resumed.
    let train = metrics_rows(&run_dir, "metrics.csv", "train");
    let iterations: Vec<u64> = train.iter().map(|r| r[0] as u64).collect();
    assert_eq!(iterations, (1..=8).collect::<Vec<_>>(), "{train:?}");
    assert!(train.iter().all(|r| r[11] >= 1.0), "every iteration updated: {train:?}");
    assert_eq!(metrics_rows(&run_dir, "metrics.csv", "test").len(), 3);
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(run_dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["iterations"], 8);
    let returns = std::fs::read_to_string(run_dir.join("returns.csv")).unwrap();
    assert_eq!(returns.lines().filter(|l| l.starts_with("train,")).count(), 8 * 8, "8 episodes per iteration, none twice");
    assert_nothing_left(&run_dir);
    // A complete run has nothing to resume.
    let out = run(&["run", "--resume", run_dir.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("is complete"), "{}", stderr(&out));
}

#[test]
fn runs_that_cannot_resume_get_one_line_and_exit_2() {
    let tmp = tempfile::tempdir().unwrap();
    let out = run(&["run", "--resume", tmp.path().join("nothing").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("is it a `sisl run` directory?"), "{}", stderr(&out));
    let cfg = config("maze2d-smoke.toml");
    for (algo, want) in [("sisl", "resuming SISL runs is not supported yet"), ("sac", "has no meta-training to resume")] {
        let (dir, pointer) = (tmp.path().join(algo), tmp.path().join(format!("{algo}.current")));
        let cache = tmp.path().join("cache");
        let prepare = ["run", cfg.to_str().unwrap(), "--algo", algo, "--out", dir.to_str().unwrap()];
        let out = run(&[&prepare[..], &["--cache", cache.to_str().unwrap(), "--prepare-only", pointer.to_str().unwrap()]].concat());
        assert!(out.status.success(), "{}", stderr(&out));
        let out = run(&["run", "--resume", dir.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
        assert!(stderr(&out).contains(want), "{algo}: {}", stderr(&out));
    }
    // A prepared SiMPL run that never checkpointed.
    let dir = tmp.path().join("simpl");
    let out =
        run(&["run", cfg.to_str().unwrap(), "--out", dir.to_str().unwrap(), "--prepare-only", tmp.path().join("p").to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let out = run(&["run", "--resume", dir.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("has no learner checkpoint"), "{}", stderr(&out));
    // Neither CONFIG nor --resume: one line naming what is missing.
    let out = run(&["run"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert_eq!(stderr(&out).trim(), "error: the following required arguments were not provided: <CONFIG>");
    // --resume takes the run's own config: giving another is an error.
    let out = run(&["run", cfg.to_str().unwrap(), "--resume", dir.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
}

//! `sisl run --resume`: a learner SIGKILLed mid-run ends the run; resuming it from the learner checkpoint (and in SISL the skill-trainer's refinement checkpoints) continues the iteration numbers with the collected buffers, and the run finishes like any other; runs that cannot resume are refused with one line.

use std::path::Path;
use std::process::{Command, Stdio};

use crate::support::{MetricsRow, assert_nothing_left, config, metrics_rows, processes_with, run, run_id, sisl, stderr, wait_for_rows};

/// Starts an 8-iteration smoke run (`extra` flags added) checkpointing every 2 iterations,
/// SIGKILLs its learner once 5 iterations are logged, checks that the run failed with the resume
/// hint, and returns the checkpoint's state.
fn kill_the_learner_after_five_iterations(run_dir: &Path, cache: &Path, extra: &[&str]) -> serde_json::Value {
    let cfg = config("maze2d-smoke.toml");
    let child = sisl()
        .args(["run", cfg.to_str().unwrap(), "--set", "run.iterations=8", "--set", "run.checkpoint_every=2"])
        .args(extra)
        .args(["--out", run_dir.to_str().unwrap(), "--cache", cache.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_rows(run_dir, 5);
    let needle = format!("--run {}", run_id(run_dir));
    assert_eq!(processes_with(&needle).iter().filter(|c| c.contains("sisl-learner")).count(), 1);
    assert!(Command::new("pkill").args(["-KILL", "-f", &format!("sisl-learner .*{needle}")]).status().unwrap().success());
    let first = child.wait_with_output().unwrap();
    assert!(!first.status.success(), "a run whose learner died fails");
    assert!(stderr(&first).contains("continue it with `sisl run --resume"), "{}", stderr(&first));
    assert!(!run_dir.join("summary.json").exists());
    let state: serde_json::Value = serde_json::from_slice(&std::fs::read(run_dir.join("checkpoints/learner/state.json")).unwrap()).unwrap();
    assert!((4..=6).contains(&state["iteration"].as_u64().unwrap()), "the last checkpoint before the kill: {state}");
    state
}

#[test]
fn a_killed_learner_resumes_from_its_checkpoint_and_the_run_completes() {
    let tmp = tempfile::tempdir().unwrap();
    let (run_dir, cache) = (tmp.path().join("run"), tmp.path().join("cache"));
    let at = kill_the_learner_after_five_iterations(&run_dir, &cache, &[])["iteration"].as_u64().unwrap();
    assert!(run_dir.join("checkpoints/learner/buffers.bin").exists());

    let out = run(&["run", "--resume", run_dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("resuming"), "{}", stderr(&out));
    let log = std::fs::read_to_string(run_dir.join("resume.log")).unwrap();
    assert!(log.contains(&format!("learner: resuming after iteration {at}")), "{log}");
    // Every iteration once, in order: those up to the checkpoint from the first run, the rest resumed.
    let train = metrics_rows(&run_dir, "metrics.csv", "train");
    let iterations: Vec<u64> = train.iter().map(|r| r["iteration"] as u64).collect();
    assert_eq!(iterations, (1..=8).collect::<Vec<_>>(), "{train:?}");
    assert!(train.iter().all(|r| r["updates"] >= 1.0), "every iteration updated: {train:?}");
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

/// What a resumed 8-iteration SISL smoke run with refreshes after 3 and 6 must show: every
/// iteration once, skill versions that went on across the resume, every iteration's refinement
/// steps once with the step count carried over, and the two copies of `B_on` equal. Returns the
/// training rows of metrics.csv.
fn assert_a_whole_resumed_sisl_run(run_dir: &Path) -> Vec<MetricsRow> {
    let train = metrics_rows(run_dir, "metrics.csv", "train");
    assert_eq!(train.iter().map(|r| r["iteration"] as u64).collect::<Vec<_>>(), (1..=8).collect::<Vec<_>>(), "{train:?}");
    // v2 from the refresh after 3, v3 after 6.
    assert_eq!(
        train.iter().map(|r| r["skill_version"]).collect::<Vec<_>>(),
        vec![1.0, 1.0, 1.0, 2.0, 2.0, 2.0, 3.0, 3.0],
        "skill versions"
    );
    let refine = std::fs::read_to_string(run_dir.join("skills-online.csv")).unwrap();
    let rows: Vec<(f64, f64)> = refine
        .lines()
        .skip(1)
        .map(|l| {
            let c: Vec<f64> = l.split(',').map(|c| c.parse().unwrap()).collect();
            (c[0], c[1])
        })
        .collect();
    assert_eq!(rows, (1..=8).map(|i| (i as f64, 20.0 * i as f64)).collect::<Vec<_>>(), "every iteration refined once: {refine}");
    // Both copies of B_on started again from the learner checkpoint's.
    let ids = |f: &str| -> Vec<Vec<u64>> { serde_json::from_slice(&std::fs::read(run_dir.join(f)).unwrap()).unwrap() };
    assert_eq!(ids("online-learner.json"), ids("online-skill-trainer.json"), "the two copies of B_on differ");
    train
}

#[test]
fn a_killed_sisl_learner_resumes_with_pi_imp_b_on_and_the_refinement_and_refreshes_on() {
    let tmp = tempfile::tempdir().unwrap();
    let (run_dir, cache) = (tmp.path().join("run"), tmp.path().join("cache"));
    // Refreshes after iterations 3 and 6; the fixed refinement budget (20 steps an iteration) so
    // the step counts of a resumed run are known in advance.
    let sisl = ["--algo", "sisl", "--set", "sisl.k_iter=3", "--set", "sisl.budget=\"fixed\""];
    let state = kill_the_learner_after_five_iterations(&run_dir, &cache, &sisl);
    let at = state["iteration"].as_u64().unwrap();
    let ckpt = run_dir.join("checkpoints/learner");
    // Checkpointed after the refresh of its iteration: v2 acts from iteration 4 on, v3 from 7 on.
    let acting = if at >= 6 { 3 } else { 2 };
    assert_eq!(state["skill_version"], acting, "{state}");
    for f in ["imp-policy.bpk", "imp-rnd.bpk", "reward.bpk", "imp-buffers.bin", "online.bin", "skills.bpk"] {
        assert!(ckpt.join(f).exists(), "{f} is in the learner checkpoint");
    }
    assert!(run_dir.join("checkpoints/skill-trainer").is_dir(), "the refinement checkpointed");

    let out = run(&["run", "--resume", run_dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let log = std::fs::read_to_string(run_dir.join("resume.log")).unwrap();
    let resumed = log.lines().find(|l| l.contains(&format!("learner: resuming after iteration {at} with π_imp"))).expect(&log);
    let b_on: usize = resumed.split(" and ").nth(1).and_then(|t| t.split(' ').next()).and_then(|n| n.parse().ok()).expect(resumed);
    assert!(b_on > 0, "B_on came back from the checkpoint: {resumed}");
    assert!(
        log.contains("skill-trainer: resuming the refinement after iteration") && log.contains(&format!("serving skills v{acting} again")),
        "{log}"
    );
    let train = assert_a_whole_resumed_sisl_run(&run_dir);
    assert!(train.iter().all(|r| r["imp_updates"] >= 1.0 && r["reward_mse"].is_finite()), "π_imp and R̂ updated every iteration: {train:?}");
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(run_dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["iterations"], 8);
    assert_nothing_left(&run_dir);
}

#[test]
fn a_skill_trainer_killed_during_a_refresh_ends_the_run_and_a_resume_redoes_the_lost_refinement_and_the_refresh() {
    let tmp = tempfile::tempdir().unwrap();
    let (run_dir, cache) = (tmp.path().join("run"), tmp.path().join("cache"));
    let cfg = config("maze2d-smoke.toml");
    // Refinement checkpoints every 2 iterations, refreshes after 3 and 6.
    let child = sisl()
        .args(["run", cfg.to_str().unwrap(), "--algo", "sisl", "--set", "run.iterations=8", "--set", "run.checkpoint_every=2"])
        .args(["--set", "sisl.k_iter=3", "--set", "sisl.budget=\"fixed\""])
        .args(["--out", run_dir.to_str().unwrap(), "--cache", cache.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Stopped once its refinement of iteration 2 is checkpointed, the skill-trainer never answers
    // the refresh after 3: the learner waits for it when the skill-trainer is killed.
    let refined_2 = run_dir.join("checkpoints/skill-trainer/iter-000002/refinement.json");
    let started = std::time::Instant::now();
    while !refined_2.exists() {
        assert!(started.elapsed() < std::time::Duration::from_secs(120), "no refinement checkpoint of iteration 2");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let needle = format!("sisl-skill-trainer .*--run {}", run_id(&run_dir));
    assert!(Command::new("pkill").args(["-STOP", "-f", &needle]).status().unwrap().success());
    wait_for_rows(&run_dir, 3);
    std::thread::sleep(std::time::Duration::from_millis(300));
    assert!(Command::new("pkill").args(["-KILL", "-f", &needle]).status().unwrap().success());
    let first = child.wait_with_output().unwrap();
    assert!(!first.status.success(), "a run whose skill-trainer died fails");
    assert!(stderr(&first).contains("skill-trainer exited early"), "{}", stderr(&first));
    assert!(stderr(&first).contains("continue it with `sisl run --resume"), "{}", stderr(&first));
    let state: serde_json::Value = serde_json::from_slice(&std::fs::read(run_dir.join("checkpoints/learner/state.json")).unwrap()).unwrap();
    assert_eq!((&state["iteration"], &state["skill_version"], &state["refresh_due"]), (&3.into(), &1.into(), &true.into()), "{state}");

    let out = run(&["run", "--resume", run_dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let log = std::fs::read_to_string(run_dir.join("resume.log")).unwrap();
    // The refinement resumes from iteration 2's checkpoint, redoes iteration 3, then the refresh.
    assert!(log.contains("skill-trainer: resuming the refinement after iteration 2 (learner: 3), serving skills v1 again"), "{log}");
    assert!(log.contains("learner: skills v2 after iteration 3"), "{log}");
    assert_a_whole_resumed_sisl_run(&run_dir);
    assert_nothing_left(&run_dir);
}

#[test]
fn runs_that_cannot_resume_get_one_line_and_exit_2() {
    let tmp = tempfile::tempdir().unwrap();
    let out = run(&["run", "--resume", tmp.path().join("nothing").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("is it a `sisl run` directory?"), "{}", stderr(&out));
    let cfg = config("maze2d-smoke.toml");
    for (algo, want) in [("sac", "has no meta-training to resume"), ("spirl", "has no meta-training to resume")] {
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

//! `sisl run` and `sisl meta-test` on the smoke preset with the real role binaries: the run directory, clean shutdown (every child gone, no iceoryx2 service left), Ctrl-C, bad flags.

use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

use crate::support::{assert_final_eval, assert_nothing_left, config, csv_rows, metrics_rows, run, sisl, sisl_smoke_ablated, stderr};

#[test]
fn simpl_runs_meta_train_and_meta_test_across_processes_and_leaves_nothing_behind() {
    let tmp = tempfile::tempdir().unwrap();
    let run_dir = tmp.path().join("run");
    let cache = tmp.path().join("cache");
    let cfg = config("maze2d-smoke.toml");
    let args = ["run", cfg.to_str().unwrap(), "--algo", "simpl", "--out", run_dir.to_str().unwrap(), "--cache", cache.to_str().unwrap()];
    let out = run(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(String::from_utf8_lossy(&out.stdout).contains("run complete: final test return"));
    let train = metrics_rows(&run_dir, "metrics.csv", "train");
    let test = metrics_rows(&run_dir, "metrics.csv", "test");
    assert_eq!(train.iter().map(|r| r["iteration"]).collect::<Vec<_>>(), vec![1.0, 2.0, 3.0, 4.0], "iterations 1..4");
    assert_eq!(test.len(), 3, "3 meta-test iterations");
    for r in train.iter().chain(&test) {
        // The first 18 columns are SiMPL's; the SISL ones are NaN here.
        assert!(r.through("wall_s").iter().all(|v| v.is_finite()), "finite metrics: {r:?}");
        assert!(r["return_imp"].is_nan(), "no π_imp in a SiMPL run");
        assert!((0.0..=1.0).contains(&r["return"]), "a Maze2D return is in [0, 1]: {}", r["return"]);
    }
    // Every ordered episode came back once: 4 tasks × (prior + posterior) per iteration, 3 test tasks per test iteration.
    assert!(train.iter().all(|r| r["episodes"] == 8.0) && test.iter().all(|r| r["episodes"] == 3.0));
    assert!(train.iter().all(|r| r["updates"] >= 1.0), "updates every iteration");
    assert_final_eval(&run_dir, "metrics.csv", "summary.json");
    for f in [
        "config.toml",
        "run.json",
        "returns.csv",
        "summary.json",
        "checkpoints/learner/state.json",
        "plots/meta-train.png",
        "plots/meta-test.png",
    ] {
        assert!(run_dir.join(f).exists(), "{f} missing");
    }
    assert_nothing_left(&run_dir);

    // A second run reuses the cached dataset and skills.
    let again = tmp.path().join("again");
    let trace = tmp.path().join("trace.json");
    let out = run(&[
        "run",
        cfg.to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
        "--cache",
        cache.to_str().unwrap(),
        "--actors",
        "1",
        "--trace",
        trace.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("(cached)"));
    // One Chrome trace with a named track per process and the spans of both roles.
    let events: Vec<serde_json::Value> = serde_json::from_slice(&std::fs::read(&trace).unwrap()).unwrap();
    let has = |pid: u64, name: &str| events.iter().any(|e| e["pid"] == pid && e["name"] == name);
    assert!(has(1, "process_name") && has(1, "update") && has(1, "collect") && has(2, "pi_l") && has(2, "env_step"));
    // The learner draws every latent and seed and stores episodes in id order: one actor or two,
    // the same episodes come back with the same returns.
    let returns = |d: &Path| std::fs::read_to_string(d.join("returns.csv")).unwrap();
    assert_eq!(returns(&run_dir), returns(&again), "the run depends on the number of actors");

    // Meta-test again from the first run's checkpoint.
    let out = run(&["meta-test", run_dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(metrics_rows(&run_dir, "metrics-meta-test.csv", "test").len(), 3);
    assert_final_eval(&run_dir, "metrics-meta-test.csv", "summary-meta-test.json");
    assert_nothing_left(&run_dir);
}

#[test]
fn sisl_runs_pi_imp_refines_and_refreshes_the_skills_with_agreeing_online_buffers() {
    let tmp = tempfile::tempdir().unwrap();
    let run_dir = tmp.path().join("run");
    let cache = tmp.path().join("cache");
    let cfg = config("maze2d-smoke.toml");
    let args = ["run", cfg.to_str().unwrap(), "--algo", "sisl", "--out", run_dir.to_str().unwrap(), "--cache", cache.to_str().unwrap()];
    let out = run(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    let train = metrics_rows(&run_dir, "metrics.csv", "train");
    assert_eq!(train.len(), 4);
    for r in &train {
        // Fairness rule: of 4 tasks, 2 run π_h (prior + posterior episode each), 2 run π_imp.
        assert_eq!(r["episodes"], 4.0, "π_h episodes per iteration");
        assert!((0.0..=1.0).contains(&r["return_imp"]), "π_imp return {}", r["return_imp"]);
        assert!(r["imp_updates"] >= 1.0 && r["imp_critic_loss"].is_finite() && r["rnd_loss"] > 0.0, "π_imp and RND updated: {r:?}");
        assert!(r["reward_mse"].is_finite(), "reward model trained");
    }
    // K_iter = 2: the skills refreshed after iteration 2 and iteration 4 is the last, so v2 acts in 3 and 4.
    assert_eq!(train.iter().map(|r| r["skill_version"]).collect::<Vec<_>>(), vec![1.0, 1.0, 2.0, 2.0], "skill versions");
    let log = stderr(&out);
    assert!(log.contains("learner: skills v2 after iteration 2; π_h, Q_h and λ re-initialised, their buffers kept"), "{log}");
    // The release's warm-up of the new π_h: one posterior episode per training task (40).
    assert!(log.contains("learner: π_h warmed up on 40 posterior episodes"), "{log}");
    let returns = std::fs::read_to_string(run_dir.join("returns.csv")).unwrap();
    assert_eq!(returns.lines().filter(|l| l.starts_with("train,") && l.ends_with(",imp")).count(), 8, "2 π_imp episodes × 4 iterations");
    // The learner and the skill-trainer built the same B_on from the one trajectory stream.
    let ids = |f: &str| -> Vec<Vec<u64>> { serde_json::from_slice(&std::fs::read(run_dir.join(f)).unwrap()).unwrap() };
    let (learner, trainer) = (ids("online-learner.json"), ids("online-skill-trainer.json"));
    assert!(learner.iter().map(Vec::len).sum::<usize>() > 0, "B_on is empty");
    assert_eq!(learner, trainer, "the two copies of B_on differ");
    // B_on started from the offline data (the default, the paper): offline ids carry bit 63.
    assert!(learner.iter().flatten().any(|&id| id >> 63 == 1), "no offline trajectory in B_on: {learner:?}");
    // Refinement steps every iteration: the first iteration the configured 20, each later one the
    // budget the learner's previous iteration logged (the paper's: π_h's update count); the
    // refreshed skills were published and saved.
    let steps: Vec<f64> = csv_rows(&run_dir, "skills-online.csv").iter().map(|r| r["step"]).collect();
    let budget: Vec<f64> = train.iter().map(|r| r["refine_steps"]).collect();
    assert_eq!(budget, train.iter().map(|r| r["updates"]).collect::<Vec<_>>(), "the paper's budget: π_h's count");
    let want: Vec<f64> = (0..4).map(|k| 20.0 + budget[..k].iter().sum::<f64>()).collect();
    assert_eq!(steps, want);
    // The skills scored on B_on's online trajectories wherever it holds any (the refining and
    // the pre-trained ones on the same windows), NaN where it holds only the offline start.
    for r in csv_rows(&run_dir, "skills-online.csv") {
        let held = r["online_return"].is_finite();
        assert_eq!((r["recon_online"].is_finite(), r["recon_online_initial"].is_finite()), (held, held), "{r:?}");
    }
    let g_off: Vec<f64> = csv_rows(&run_dir, "skills-online.csv").iter().map(|r| r["offline_return"]).collect();
    assert!(g_off[0] == 1.0 && g_off.iter().any(|&g| g != 1.0), "relabelling moves Ḡ_off from the starting priority 1: {g_off:?}");
    let windows: Vec<f64> = csv_rows(&run_dir, "skills-online.csv").iter().map(|r| r["offline_windows"]).collect();
    assert!(windows.iter().all(|&n| n > 0.0), "(1 − β) of every batch from B_off: {windows:?}");
    let published = std::fs::read_to_string(run_dir.join("published.jsonl")).unwrap();
    assert_eq!(published.lines().count(), 2, "v1 (pre-trained) and v2 (refined)");
    assert!(run_dir.join("skills/checkpoints/model.bpk").exists());
    assert_nothing_left(&run_dir);
    crate::analyses::draw_the_analyses(&run_dir, None);
    crate::analyses::analyses_refuse(&run_dir, tmp.path());

    // A meta-test rerun acts with the refined skills; an ablation is one flag.
    let out = run(&["meta-test", run_dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let served = format!("step {}", 400 + steps[1] as usize);
    assert!(stderr(&out).contains(&served), "the refined skills (400 pre-training + the refinement's steps) are served: {}", stderr(&out));
    let (ablated, _) = sisl_smoke_ablated(tmp.path(), "no_imp");
    let train = metrics_rows(&ablated, "metrics.csv", "train");
    assert!(train.iter().all(|r| r["episodes"] == 8.0 && r["return_imp"].is_nan()), "no_imp: every task runs π_h");
}

#[test]
fn ctrl_c_stops_every_role_within_seconds_with_a_final_checkpoint() {
    let tmp = tempfile::tempdir().unwrap();
    let run_dir = tmp.path().join("run");
    let cache = tmp.path().join("cache");
    let cfg = config("maze2d-smoke.toml");
    let mut child = sisl()
        .args(["run", cfg.to_str().unwrap(), "--out", run_dir.to_str().unwrap(), "--cache", cache.to_str().unwrap()])
        .args(["--set", "run.iterations=100000", "--set", "run.checkpoint_every=100000"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while metrics_rows_or_empty(&run_dir).len() < 2 {
        assert!(started.elapsed() < Duration::from_secs(120), "the run did not start iterating");
        std::thread::sleep(Duration::from_millis(50));
    }
    // SAFETY: plain kill(2) on our child.
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) };
    let sent = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(sent.elapsed() < Duration::from_secs(10), "sisl run did not stop within 10 s of SIGINT");
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert_eq!(status.code(), Some(130), "{err}");
    let state: serde_json::Value = serde_json::from_slice(&std::fs::read(run_dir.join("checkpoints/learner/state.json")).unwrap()).unwrap();
    assert!(state["iteration"].as_u64().unwrap() >= 2, "the final checkpoint holds the iterations done: {state}");
    assert_nothing_left(&run_dir);
}

fn metrics_rows_or_empty(run_dir: &Path) -> Vec<String> {
    std::fs::read_to_string(run_dir.join("metrics.csv")).map(|t| t.lines().skip(1).map(String::from).collect()).unwrap_or_default()
}

#[test]
fn bad_run_flags_get_one_line_and_exit_2() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = config("maze2d-smoke.toml");
    let out_dir = tmp.path().join("r");
    let base = ["run", cfg.to_str().unwrap(), "--out", out_dir.to_str().unwrap()];
    for (extra, needle) in [
        (vec!["--algo", "dreamer"], "unknown algorithm 'dreamer'"),
        (vec!["--set", "nonsense"], "expected key=value"),
        (vec!["--set", "run.actors=0"], "run.actors"),
        (vec!["--set", "dataset.noise=-1"], "dataset.noise"),
        (vec!["--set", "high_level.net.hidden=[0]"], "high_level.net.hidden"),
        (vec!["--set", "run.device=\"tpu\""], "run.device"),
        (vec!["--set", "skills.device=\"tpu\""], "skills.device"),
        (vec!["--set", "high_level.net.activation=\"tanh\""], "unknown variant `tanh`"),
        (vec!["--set", "skills.loss_reduction=\"max\""], "unknown variant `max`"),
        (vec!["--set", "sisl.imp.rnd.train_every=0"], "sisl.imp.rnd.train_every"),
    ]
    .into_iter()
    .chain(cfg!(not(feature = "wgpu")).then(|| (vec!["--set", "run.device=\"wgpu\""], "--features wgpu")))
    {
        let out = run(&[&base[..], &extra[..]].concat());
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{extra:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{extra:?}: {err}");
        assert!(err.contains(needle), "{extra:?}: {err}");
        assert!(!out_dir.exists(), "{extra:?} left a run directory");
    }
}

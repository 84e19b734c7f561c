//! `sisl skills`: training writes its run directory, bad datasets are refused, and a second process receives the published weights.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Output, Stdio};

use crate::support::{config, run, sisl, stderr};

fn small_dataset(dir: &Path, transitions: &str) -> std::path::PathBuf {
    let out = dir.join("d.npz");
    let cfg = config("maze2d.toml");
    let o = run(&["dataset", cfg.to_str().unwrap(), "--noise", "0.5", "--transitions", transitions, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    out
}

/// `sisl skills` on the maze2d config with `ds` into `out`, then `extra` flags.
fn train(ds: &Path, out: &Path, extra: &[&str]) -> Output {
    let cfg = config("maze2d.toml");
    let mut args = vec!["skills", cfg.to_str().unwrap(), "--dataset", ds.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    run(&args)
}

/// `o` failed with exit 2 and one stderr line containing `needle`, and left no `out` behind.
fn assert_refused(o: &Output, needle: &str, out: &Path) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains(needle), "{err}");
    assert!(!out.exists(), "no run directory after: {err}");
}

#[test]
fn training_writes_metrics_checkpoints_and_a_summary() {
    let dir = tempfile::tempdir().unwrap();
    let ds = small_dataset(dir.path(), "4000");
    let out = dir.path().join("run");
    let o = train(&ds, &out, &["--steps", "30", "--set", "skills.eval_every=10"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let metrics = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    let mut lines = metrics.lines();
    assert!(lines.next().unwrap().starts_with("step,epoch,loss,recon_nll,kl_q,kl_prior,grad_norm,steps_per_s,train_mse,holdout_mse"));
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|c| c.parse().unwrap()).collect()).collect();
    let steps: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    assert_eq!(steps, [10.0, 20.0, 30.0], "--set skills.eval_every=10: one row per 10 steps");
    let recorded = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(recorded.contains("eval_every = 10"), "the override is recorded:\n{recorded}");
    let last = rows.last().unwrap();
    assert!(last.iter().all(|v| v.is_finite()), "{last:?}");
    for f in ["config.toml", "skills.json", "summary.json", "checkpoints/model.bpk", "checkpoints/optim.bpk", "checkpoints/state.json"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let again = train(&ds, &out, &["--steps", "30"]);
    assert_eq!(again.status.code(), Some(2), "an existing run is not overwritten");

    let o = run(&["skills-plot", out.to_str().unwrap(), "--starts", "2", "--rollouts", "1", "--skills", "3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["prior_rollouts.png", "reconstructions.png", "metrics.png"] {
        let bytes = std::fs::read(out.join("plots").join(f)).unwrap();
        assert!(bytes.len() > 1000 && bytes.starts_with(b"\x89PNG"), "{f} is not a PNG");
    }
    let o = run(&["skills-plot", dir.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "a directory that is not a skill run: {}", stderr(&o));
    assert!(stderr(&o).contains("is not a skill run"), "{}", stderr(&o));
}

#[test]
fn bad_datasets_are_refused_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.npz");
    std::fs::write(&junk, b"nope").unwrap();
    for (ds, needle) in [(junk.clone(), "not an .npz archive"), (dir.path().join("missing.npz"), "cannot read")] {
        let out = dir.path().join("run");
        assert_refused(&train(&ds, &out, &["--steps", "5"]), needle, &out);
    }
}

#[test]
fn a_bad_override_is_one_line_and_leaves_no_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let ds = dir.path().join("never-read.npz");
    for (set, needle) in [("skills.lr=-1", "invalid setting skills.lr"), ("skills.device=\"tpu\"", "--set skills.device=\"tpu\"")] {
        assert_refused(&train(&ds, &out, &["--set", set]), needle, &out);
    }
}

#[test]
fn a_second_process_receives_both_published_versions() {
    let dir = tempfile::tempdir().unwrap();
    let ds = small_dataset(dir.path(), "3000");
    let cfg = config("maze2d.toml");
    let run_id = format!("test-{}", std::process::id());
    let mut watcher = sisl()
        .args(["skills-watch", cfg.to_str().unwrap(), "--run", &run_id, "--count", "2", "--timeout", "120"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the watcher has subscribed.
    let mut err_lines = BufReader::new(watcher.stderr.take().unwrap()).lines();
    let first = err_lines.next().unwrap().unwrap();
    assert!(first.starts_with("listening on"), "{first}");
    let out = dir.path().join("run");
    let o = train(&ds, &out, &["--steps", "20", "--checkpoint-every", "10", "--publish", &run_id]);
    assert!(o.status.success(), "{}", stderr(&o));
    let received = watcher.wait_with_output().unwrap();
    assert!(received.status.success(), "watcher failed");
    let got: Vec<serde_json::Value> =
        String::from_utf8(received.stdout).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let sent: Vec<serde_json::Value> =
        std::fs::read_to_string(out.join("published.jsonl")).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(sent.len(), 2);
    assert_eq!(got.len(), 2);
    for (g, s) in got.iter().zip(&sent) {
        assert_eq!(g["version"], s["version"]);
        assert_eq!(g["step"], s["step"]);
        assert_eq!(g["probe"], s["probe"], "the receiver's network computes what the trainer's did");
    }
    assert_eq!((got[0]["version"].as_u64(), got[1]["version"].as_u64()), (Some(1), Some(2)));
    assert_ne!(got[0]["probe"], got[1]["probe"], "training changed the weights between versions");
}

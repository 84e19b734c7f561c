//! Crash survival on the smoke preset: an actor SIGKILLed mid-run is restarted by `sisl run`, or — when nothing restarts it — its episodes go to the living actors; either way the run completes with every episode counted once and the same returns as an undisturbed run.

use std::io::BufRead;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::support::{config, metrics_rows, processes_with, run, run_id, sisl, stderr, wait_for_rows};

const ITERATIONS: &str = "run.iterations=30";

/// Freezes actor `id` of the run in `run_dir` (SIGSTOP), waits until the learner must be waiting for
/// its episodes, then SIGKILLs it: a death in the middle of an iteration, every time. Returns when
/// the kill was sent.
///
/// A frozen actor is alive, so the next work order gives it episodes and the learner then waits for
/// them; that order comes within one iteration. So the freeze lasts twice the longest iteration so far
/// (at least 1.5 s): on a loaded machine a fixed wait can end while the learner is still updating, and
/// a kill before the next order leaves the dead actor out of it, with nothing to reassign.
pub fn kill_actor_mid_iteration(run_dir: &Path, id: u32) -> Instant {
    let needle = format!("{} --id {id}", run_id(run_dir));
    let found: Vec<String> = processes_with(&needle).into_iter().filter(|c| c.contains("sisl-actor")).collect();
    assert_eq!(found.len(), 1, "actor {id}: {found:?}");
    let signal = |sig: &str| assert!(Command::new("pkill").args([sig, "-f", &needle]).status().unwrap().success(), "pkill {sig}");
    signal("-STOP");
    std::thread::sleep(Duration::from_millis(1500).max(longest_iteration(run_dir) * 2));
    signal("-KILL");
    Instant::now()
}

/// The longest gap between consecutive meta-training rows of `metrics.csv` (its `wall_s` column).
fn longest_iteration(run_dir: &Path) -> Duration {
    let rows = metrics_rows(run_dir, "metrics.csv", "train");
    Duration::from_secs_f64(rows.windows(2).map(|w| w[1]["wall_s"] - w[0]["wall_s"]).fold(0.0, f64::max))
}

fn summary(run_dir: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(run_dir.join("summary.json")).unwrap()).unwrap()
}

fn returns(run_dir: &Path) -> String {
    std::fs::read_to_string(run_dir.join("returns.csv")).unwrap()
}

fn assert_complete(run_dir: &Path) {
    let train = metrics_rows(run_dir, "metrics.csv", "train");
    assert_eq!(train.len(), 30);
    assert!(train.iter().all(|r| r["episodes"] == 8.0), "every iteration counted its 8 episodes once");
    assert_eq!(summary(run_dir)["iterations"], 30);
}

#[test]
fn a_killed_actor_costs_no_iteration_and_changes_no_result() {
    let tmp = tempfile::tempdir().unwrap();
    let cache = tmp.path().join("cache");
    let cfg = config("maze2d-smoke.toml");
    let start = |dir: &Path| -> Child {
        let args = ["run", cfg.to_str().unwrap(), "--set", ITERATIONS, "--out", dir.to_str().unwrap(), "--cache", cache.to_str().unwrap()];
        sisl().args(args).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap()
    };
    // Undisturbed reference.
    let reference = tmp.path().join("reference");
    let out = start(&reference).wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));

    // `sisl run` restarts the killed actor, which takes its id back.
    let restarted = tmp.path().join("restarted");
    let child = start(&restarted);
    wait_for_rows(&restarted, 3);
    kill_actor_mid_iteration(&restarted, 1);
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("sisl: actor-1 died (killed by a signal); restarting it (1/3)"), "{}", stderr(&out));
    assert_complete(&restarted);
    assert_eq!(returns(&restarted), returns(&reference), "the killed actor changed the results");

    // Roles started separately (as in docker compose) and nothing restarts the actor: the learner
    // hands its episodes to the two others.
    let pointer = tmp.path().join("current");
    let alone = tmp.path().join("alone");
    let args = ["run", cfg.to_str().unwrap(), "--set", ITERATIONS, "--out", alone.to_str().unwrap(), "--cache", cache.to_str().unwrap()];
    let o = run(&[&args[..], &["--prepare-only", pointer.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let role =
        |name: &str| sisl().args(["role", name, pointer.to_str().unwrap()]).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    let others: Vec<Child> = ["skill-trainer", "actor", "actor", "actor"].iter().map(|r| role(r)).collect();
    let mut learner = role("learner");
    // The learner's log, line by line with the time each arrived.
    let log = std::io::BufReader::new(learner.stderr.take().unwrap());
    let lines = std::thread::spawn(move || log.lines().map_while(Result::ok).map(|l| (Instant::now(), l)).collect::<Vec<_>>());
    wait_for_rows(&alone, 3);
    let killed = kill_actor_mid_iteration(&alone, 2);
    assert!(learner.wait().unwrap().success());
    let lines = lines.join().unwrap();
    let all: Vec<&str> = lines.iter().map(|(_, l)| l.as_str()).collect();
    let (at, _) = lines.iter().find(|(_, l)| l.contains("warning: learner: actor {2} is gone;")).unwrap_or_else(|| panic!("{all:#?}"));
    // Dead-node detection runs every 250 ms while the learner waits (printed, not asserted as a speed).
    eprintln!("actor SIGKILL → its episodes reassigned: {:?}", at.duration_since(killed));
    assert!(at.duration_since(killed) < Duration::from_secs(30), "reassigned only after {:?}", at.duration_since(killed));
    for mut c in others {
        let _ = c.wait();
    }
    assert_complete(&alone);
    assert!(summary(&alone)["reassigned_episodes"].as_u64().unwrap() > 0);
    assert_eq!(returns(&alone), returns(&reference), "reassigned episodes changed the results");
}

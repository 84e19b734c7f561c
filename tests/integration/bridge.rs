//! Two hosts that share no memory (two iceoryx2 domains, `SISL_IPC_DOMAIN`), joined only by `sisl role bridge` over zenoh on loopback TCP: the learner's host runs the skill-trainer, learner and a listening bridge, the actor host a connecting bridge and the actors; the run completes with every episode carried across.

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::support::{metrics_rows, prepare_smoke, processes_with, run, run_id, sisl, stderr, wait_for_rows};
use crate::survival::kill_actor_mid_iteration;

/// A role process of one host, its stderr in a file.
struct Proc {
    name: String,
    child: Child,
    log: std::path::PathBuf,
}

impl Proc {
    /// `sisl role ROLE POINTER EXTRA…` in iceoryx2 domain `domain`.
    fn start(dir: &std::path::Path, domain: &str, name: &str, pointer: &std::path::Path, extra: &[&str]) -> Proc {
        static STARTED: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = STARTED.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let log = dir.join(format!("{n}-{domain}-{name}.log"));
        let mut cmd: Command = sisl();
        cmd.env("SISL_IPC_DOMAIN", domain).args(["role", name, pointer.to_str().unwrap()]).args(extra);
        let child = cmd.stdout(Stdio::null()).stderr(std::fs::File::create(&log).unwrap()).spawn().unwrap();
        Proc { name: name.to_string(), child, log }
    }

    fn log(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }
}

/// Waits for every process to exit; the first to fail (except process `killed`, which the test
/// killed), or running past `limit`, stops the rest and fails the test with every log.
fn wait_all(procs: &mut [Proc], limit: Duration, killed: Option<usize>) {
    let started = Instant::now();
    let logs = |procs: &[Proc]| procs.iter().map(|p| format!("--- {}\n{}", p.name, p.log())).collect::<Vec<_>>().join("\n");
    // SIGTERM: `sisl role` forwards it to its role process, so nothing is left behind.
    let stop = |procs: &mut [Proc]| {
        procs.iter().for_each(|p| {
            // SAFETY: kill(2) takes any pid and signal number; the pid is our own child's.
            unsafe { libc::kill(p.child.id() as i32, libc::SIGTERM) };
        })
    };
    let mut done = vec![false; procs.len()];
    while done.iter().any(|d| !d) {
        for (i, p) in procs.iter_mut().enumerate() {
            if !done[i]
                && let Some(status) = p.child.try_wait().unwrap()
            {
                done[i] = true;
                if !status.success() && killed != Some(i) {
                    stop(procs);
                    panic!("{} exited with {status}\n{}", procs[i].name, logs(procs));
                }
            }
        }
        if started.elapsed() > limit {
            stop(procs);
            panic!("the run did not finish within {limit:?}\n{}", logs(procs));
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// A TCP port nothing listens on now.
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// The "N trajectories relayed" of a bridge's last line.
fn relayed(log: &str) -> u64 {
    let done = log.lines().find(|l| l.contains(": done: ")).unwrap_or_else(|| panic!("no done line: {log}"));
    done.split(", ").find_map(|p| p.strip_suffix(" trajectories relayed")).unwrap().parse().unwrap()
}

/// The processes of the two hosts (learner host: skill-trainer, listening bridge, learner; actor
/// host: connecting bridge, `actors` actors with ids from 5), in two fresh iceoryx2 domains.
struct TwoHosts {
    procs: Vec<Proc>,
    domains: [String; 2],
}

const HUB_BRIDGE: usize = 1;
const REMOTE_BRIDGE: usize = 2;
const LEARNER: usize = 3;

impl TwoHosts {
    /// `test` tells apart the domains of tests running at once in this process.
    fn start(dir: &std::path::Path, pointer: &std::path::Path, actors: usize, test: &str) -> TwoHosts {
        let tag = format!("{}{test}", std::process::id());
        let (hub, remote) = (format!("hub{tag}"), format!("remote{tag}"));
        let endpoint = format!("tcp/127.0.0.1:{}", free_port());
        let mut procs = vec![
            Proc::start(dir, &hub, "skill-trainer", pointer, &[]),
            Proc::start(dir, &hub, "bridge", pointer, &["--listen", &endpoint]),
            Proc::start(dir, &remote, "bridge", pointer, &["--connect", &endpoint]),
            Proc::start(dir, &hub, "learner", pointer, &[]),
        ];
        for _ in 0..actors {
            procs.push(Proc::start(dir, &remote, "actor", pointer, &["--first-id", "5"]));
        }
        TwoHosts { procs, domains: [hub, remote] }
    }

    /// Checks that nothing of run `run_dir` is left, then removes what iceoryx2 keeps of the two
    /// domains (their directories and node-management segments).
    fn finish(self, run_dir: &std::path::Path) {
        let id = run_id(run_dir);
        assert!(processes_with(&id).is_empty(), "processes of run {id} remain: {:?}", processes_with(&id));
        // This test process is in neither domain: nothing of the run was ever visible here.
        assert!(sisl_protocol::services_with_prefix(&format!("sisl/{id}/")).unwrap().is_empty());
        for domain in &self.domains {
            let _ = std::fs::remove_dir_all(format!("/tmp/iceoryx2/domains/{domain}"));
            for e in std::fs::read_dir("/dev/shm").into_iter().flatten().flatten() {
                if e.file_name().to_string_lossy().starts_with(&format!("iox2_{domain}_")) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
    }
}

fn summary(run_dir: &std::path::Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(run_dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn a_run_completes_with_its_actors_on_another_host_reached_only_through_the_bridges() {
    let tmp = tempfile::tempdir().unwrap();
    let (pointer, run_dir) = prepare_smoke(tmp.path(), "simpl", &[]);
    let mut hosts = TwoHosts::start(tmp.path(), &pointer, 2, "a");
    wait_all(&mut hosts.procs, Duration::from_secs(240), None);
    let p = &hosts.procs;
    let (hub_log, remote_log, learner_log) = (p[HUB_BRIDGE].log(), p[REMOTE_BRIDGE].log(), p[LEARNER].log());
    assert!(learner_log.contains("learner: 2 actors connected"), "{learner_log}");
    assert!(hub_log.contains("remote actor 5 joined") && hub_log.contains("remote actor 6 joined"), "{hub_log}");
    assert_eq!(metrics_rows(&run_dir, "metrics.csv", "train").len(), 4);
    assert_eq!(metrics_rows(&run_dir, "metrics.csv", "test").len(), 3);
    // Every episode the learner counted crossed the bridge: none could have gone another way.
    let (sent, received) = (relayed(&remote_log), relayed(&hub_log));
    assert!(sent > 0 && sent == received, "actor host sent {sent}, learner host received {received}\n{hub_log}\n{remote_log}");
    assert!(hub_log.contains("0 messages dropped") && remote_log.contains("0 messages dropped"), "{hub_log}\n{remote_log}");
    hosts.finish(&run_dir);
}

#[test]
fn a_remote_actor_killed_mid_iteration_has_its_episodes_reassigned_through_the_presence_tokens() {
    let tmp = tempfile::tempdir().unwrap();
    let (pointer, run_dir) = prepare_smoke(tmp.path(), "simpl", &["--set", "run.iterations=12"]);
    let mut hosts = TwoHosts::start(tmp.path(), &pointer, 3, "k");
    wait_for_rows(&run_dir, 4);
    let victim = hosts.procs.len() - 1;
    let id: u32 = hosts.procs[victim].log().lines().find_map(|l| l.strip_prefix("sisl: actor-")?.split(' ').next()?.parse().ok()).unwrap();
    let killed = kill_actor_mid_iteration(&run_dir, id);
    let gone = format!("warning: learner: actor {{{id}}} is gone;");
    while !hosts.procs[LEARNER].log().contains(&gone) && killed.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(5));
    }
    // Printed, not asserted as a speed: actor host presence check (250 ms) + zenoh + the learner's (250 ms).
    eprintln!("remote actor SIGKILL → its episodes reassigned: {:?}", killed.elapsed());
    wait_all(&mut hosts.procs, Duration::from_secs(240), Some(victim));
    let (hub_log, learner_log) = (hosts.procs[HUB_BRIDGE].log(), hosts.procs[LEARNER].log());
    assert!(hub_log.contains(&format!("remote actor {id} is gone")), "{hub_log}");
    assert!(learner_log.contains(&format!("warning: learner: actor {{{id}}} is gone;")), "{learner_log}");
    let train = metrics_rows(&run_dir, "metrics.csv", "train");
    assert_eq!(train.len(), 12);
    assert!(train.iter().all(|r| r["episodes"] == 8.0), "every iteration counted its 8 episodes once");
    assert!(summary(&run_dir)["reassigned_episodes"].as_u64().unwrap() > 0);
    hosts.finish(&run_dir);
}

#[test]
fn a_bridge_without_an_endpoint_or_with_a_bad_one_gets_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let (pointer, _) = prepare_smoke(tmp.path(), "sac", &[]);
    let o = run(&["role", "bridge", pointer.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("give --listen ENDPOINT"), "{}", stderr(&o));
    let o = run(&["role", "bridge", pointer.to_str().unwrap(), "--connect", "nonsense"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("bad endpoint \"nonsense\""), "{}", stderr(&o));
    let o = sisl().env("SISL_IPC_DOMAIN", "a/b").args(["role", "actor", pointer.to_str().unwrap()]).output().unwrap();
    assert!(!o.status.success());
    assert!(stderr(&o).contains("SISL_IPC_DOMAIN"), "{}", stderr(&o));
}

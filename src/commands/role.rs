//! `sisl role ROLE RUN`: one role of a prepared run as this process's child — the entry of each docker compose service: the arguments `sisl run` would give it, an actor id claimed from the run's free slots, signals forwarded, the curves plotted after the learner.

use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::Context;
use sisl_config::cli::bad_input;
use sisl_config::run_dir::RunDir;
use sisl_protocol::{clean_dead_nodes, shutdown};

use crate::cli::{RoleArgs, RoleName};
use crate::launch::{RunInfo, actor_role, roles};
use crate::plot;
use crate::supervise::{Role, progress_message, role_binary};

/// Actor ids a run hands out (the learner addresses episodes to ids 0..N).
const MAX_ACTORS: usize = 64;

/// `path` itself when it is a directory, else the run directory whose path the file holds.
fn resolve(path: &Path) -> anyhow::Result<PathBuf> {
    if path.is_dir() {
        return Ok(path.to_path_buf());
    }
    let text = std::fs::read_to_string(path).map_err(|e| {
        bad_input(format!("cannot read {}: {e} (a run directory, or the file `sisl run --prepare-only` wrote)", path.display()))
    })?;
    Ok(PathBuf::from(text.trim()))
}

/// The lowest actor id no live actor of the run holds: an exclusive lock on RUN_DIR/.actors/ID.lock,
/// kept by this process for its life (the kernel releases it when the process dies, so a restarted
/// actor takes the id of the one that died).
fn claim_actor_id(run_dir: &Path, first: usize) -> anyhow::Result<(usize, std::fs::File)> {
    if first >= MAX_ACTORS {
        return Err(bad_input(format!("--first-id {first}: actor ids of a run go from 0 to {}", MAX_ACTORS - 1)));
    }
    let dir = run_dir.join(".actors");
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    for id in first..MAX_ACTORS {
        let path = dir.join(format!("{id}.lock"));
        let file = std::fs::OpenOptions::new().create(true).truncate(false).write(true).open(&path)?;
        if file.try_lock().is_ok() {
            return Ok((id, file));
        }
    }
    anyhow::bail!("all actor ids {first}..{MAX_ACTORS} of {} are taken", run_dir.display())
}

pub fn run(args: RoleArgs) -> anyhow::Result<()> {
    let run_dir = resolve(&args.run)?;
    let info_path = RunDir::new(&run_dir).info();
    let text = std::fs::read(&info_path).map_err(|e| {
        bad_input(format!("cannot read {}: {e} (prepare it with `sisl run CONFIG --prepare-only FILE`)", info_path.display()))
    })?;
    let mut info: RunInfo = serde_json::from_slice(&text).map_err(|e| bad_input(format!("{}: {e}", info_path.display())))?;
    // The actors are started elsewhere (containers): the learner counts those that connect.
    info.actors = 0;
    let _slot;
    let named =
        |name: &str| -> anyhow::Result<Option<Role>> { Ok(roles(&run_dir, &info, &[], false)?.into_iter().find(|r| r.name == name)) };
    let mut role: Role = match args.role {
        RoleName::SkillTrainer => match named("skill-trainer")? {
            Some(role) => role,
            None => {
                eprintln!("sisl: run {} ({}) uses no skills: no skill-trainer needed", info.run_id, info.algo.name());
                return Ok(());
            }
        },
        RoleName::Learner => named("learner")?.expect("every run has a learner"),
        RoleName::Actor => {
            let (id, lock) = claim_actor_id(&run_dir, args.first_id)?;
            _slot = lock;
            actor_role(&run_dir, &info, id)?
        }
        RoleName::Bridge => bridge_role(&run_dir, &info, &args)?,
    };
    if args.role == RoleName::SkillTrainer {
        let cleaned = clean_dead_nodes();
        if cleaned > 0 {
            eprintln!("sisl: removed the shared-memory leftovers of {cleaned} dead iceoryx2 nodes");
        }
    }
    // SISL_TRACE=1 (docker compose passes it through): each learner and actor writes its Chrome
    // trace into RUN_DIR/traces/.
    let from_env = std::env::var_os("SISL_TRACE")
        .filter(|v| !v.is_empty() && v != "0")
        .map(|_| run_dir.join("traces").join(format!("{}.json", role.name)));
    let trace = if matches!(args.role, RoleName::SkillTrainer | RoleName::Bridge) { None } else { args.trace.clone().or(from_env) };
    if let Some(trace) = &trace {
        if let Some(dir) = trace.parent() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        role.args.extend(["--trace".to_string(), trace.display().to_string()]);
    }
    eprintln!("sisl: {} of run {} in {}", role.name, info.run_id, run_dir.display());
    let code = run_child(&role)?;
    if args.role == RoleName::Learner && code == 0 {
        plot::run_plots(&run_dir)?;
    }
    if code != 0 {
        std::process::exit(code);
    }
    Ok(())
}

/// The bridge of this host: `--listen` on the learner's host, `--connect` on an actor host.
fn bridge_role(run_dir: &Path, info: &RunInfo, args: &RoleArgs) -> anyhow::Result<Role> {
    let mut bridge_args = vec![RunDir::new(run_dir).config().display().to_string(), "--run".into(), info.run_id.clone()];
    match (args.listen.is_empty(), args.connect.is_empty()) {
        (false, _) => args.listen.iter().for_each(|e| bridge_args.extend(["--listen".into(), e.clone()])),
        (true, false) => args.connect.iter().for_each(|e| bridge_args.extend(["--connect".into(), e.clone()])),
        (true, true) => {
            return Err(bad_input("sisl role bridge: give --listen ENDPOINT on the learner's host or --connect ENDPOINT on an actor host"));
        }
    }
    Ok(Role { name: "bridge".into(), program: role_binary("sisl-bridge")?, args: bridge_args, restart: false })
}

/// Runs the role to its end, forwarding SIGINT/SIGTERM as SIGTERM and the learner's progress lines
/// as one short line every 5 s; returns its exit code (128 + signal when a signal ended it).
fn run_child(role: &Role) -> anyhow::Result<i32> {
    shutdown::install();
    let mut child = Command::new(&role.program)
        .args(&role.args)
        .stdout(Stdio::piped())
        .spawn()
        .with_context(|| format!("starting {}", role.program.display()))?;
    let stdout = child.stdout.take().expect("piped");
    let name = role.name.clone();
    let lines = std::thread::spawn(move || {
        let mut last = Instant::now() - Duration::from_secs(5);
        for line in std::io::BufReader::new(stdout).lines().map_while(Result::ok) {
            match line.strip_prefix("@progress ") {
                Some(json) if last.elapsed() >= Duration::from_secs(5) => {
                    last = Instant::now();
                    if let Some(msg) = progress_message(json) {
                        println!("[{name}] {msg}");
                    }
                }
                Some(_) => {}
                None => println!("[{name}] {line}"),
            }
        }
    });
    let mut forwarded = false;
    let status = loop {
        if let Some(status) = child.try_wait()? {
            break status;
        }
        if shutdown::requested() && !forwarded {
            forwarded = true;
            // SAFETY: kill(2) on our own child's pid.
            unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let _ = lines.join();
    use std::os::unix::process::ExitStatusExt;
    Ok(status.code().unwrap_or_else(|| 128 + status.signal().unwrap_or(0)))
}

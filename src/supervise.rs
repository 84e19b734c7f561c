//! Launches a run's roles as child processes (tokio), forwards their logs, drives the progress line, and stops them all — on success, on Ctrl-C, or when one fails with that role's error.

use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::Duration;

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};
use tokio::io::{AsyncBufReadExt, BufReader};
use tokio::process::{Child, Command};
use tokio::sync::mpsc;

/// One child process of a run.
pub struct Role {
    /// Shown in logs and errors: `learner`, `actor-0`, ...
    pub name: String,
    pub program: PathBuf,
    pub args: Vec<String>,
    /// Started again (up to [`RESTARTS`] times) when it dies before the run ends: the learner
    /// hands a dead actor's episodes to the others and takes the restarted one back.
    pub restart: bool,
}

/// How often one role is restarted before its failure ends the run.
pub const RESTARTS: u32 = 3;

/// Finds a role binary next to this executable (`target/release/` or an install dir).
pub fn role_binary(name: &str) -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe().context("locating the sisl executable")?;
    let path = exe.parent().map(|d| d.join(name)).unwrap_or_else(|| PathBuf::from(name));
    if !path.exists() {
        bail!("{} not found next to {} (build every role with `cargo build --release`)", name, exe.display());
    }
    Ok(path)
}

enum Event {
    Line { role: usize, text: String, stderr: bool },
    Exited { role: usize, code: Option<i32> },
}

/// How the run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    Completed,
    Interrupted,
}

fn spawn(role: &Role, index: usize, tx: mpsc::UnboundedSender<Event>) -> anyhow::Result<Child> {
    let mut child = Command::new(&role.program)
        .args(&role.args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .kill_on_drop(true)
        .spawn()
        .with_context(|| format!("starting {} ({})", role.name, role.program.display()))?;
    for (stream, stderr) in [
        (child.stdout.take().map(|s| Box::new(s) as Box<dyn tokio::io::AsyncRead + Unpin + Send>), false),
        (child.stderr.take().map(|s| Box::new(s) as Box<dyn tokio::io::AsyncRead + Unpin + Send>), true),
    ] {
        let Some(stream) = stream else { continue };
        let tx = tx.clone();
        tokio::spawn(async move {
            let mut lines = BufReader::new(stream).lines();
            while let Ok(Some(text)) = lines.next_line().await {
                let _ = tx.send(Event::Line { role: index, text, stderr });
            }
        });
    }
    Ok(child)
}

pub fn progress_message(json: &str) -> Option<String> {
    let v: serde_json::Value = serde_json::from_str(json).ok()?;
    let f = |k: &str| v.get(k).and_then(serde_json::Value::as_f64).unwrap_or(f64::NAN);
    Some(format!(
        "{} {}/{}  return {:.3}  success {:.0}%  {:.0} env steps/s  {:.1} updates/s",
        v.get("phase")?.as_str()?,
        f("iteration"),
        f("of"),
        f("return"),
        100.0 * f("success"),
        f("env_steps_per_s"),
        f("updates_per_s")
    ))
}

/// Runs `roles` until the one at `clock` (the learner) exits; the others must outlive it.
/// Their output is forwarded with a `[name]` prefix (to `log` as well, if given); the
/// learner's `@progress` lines drive one progress line.
pub fn supervise(roles: Vec<Role>, clock: usize, log: Option<&Path>) -> anyhow::Result<Outcome> {
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(1).enable_all().build()?;
    rt.block_on(run(roles, clock, log))
}

async fn run(roles: Vec<Role>, clock: usize, log: Option<&Path>) -> anyhow::Result<Outcome> {
    let (tx, mut rx) = mpsc::unbounded_channel();
    let mut children = Vec::new();
    let mut pids = Vec::new();
    for (i, role) in roles.iter().enumerate() {
        let mut child = spawn(role, i, tx.clone())?;
        pids.push(child.id().unwrap_or(0));
        let tx = tx.clone();
        let wait = tokio::spawn(async move {
            let status = child.wait().await;
            let _ = tx.send(Event::Exited { role: i, code: status.ok().and_then(|s| s.code()) });
            child
        });
        children.push(wait);
    }
    let respawn = tx.clone();
    drop(tx);
    let mut signals = Signals { pids };
    let mut restarts = vec![0u32; roles.len()];
    let bar =
        ProgressBar::new_spinner().with_style(ProgressStyle::with_template("{spinner} {elapsed_precise} {msg}").expect("valid template"));
    bar.enable_steady_tick(Duration::from_millis(250));
    let mut logfile = log.map(std::fs::File::create).transpose().context("creating the run log")?;
    let mut last_err: Vec<String> = vec![String::new(); roles.len()];
    let mut exited: Vec<Option<Option<i32>>> = vec![None; roles.len()];
    let mut interrupted = false;
    let mut failure: Option<String> = None;
    let mut early: Option<String> = None;
    let mut stopping_since: Option<tokio::time::Instant> = None;
    let ctrl_c = tokio::signal::ctrl_c();
    tokio::pin!(ctrl_c);
    let mut sigterm = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())?;
    loop {
        if exited.iter().all(Option::is_some) {
            break;
        }
        let deadline = stopping_since.map(|t| t + Duration::from_secs(15));
        tokio::select! {
            ev = rx.recv() => match ev {
                None => break,
                Some(Event::Line { role, text, stderr }) => {
                    if role == clock && !stderr && let Some(json) = text.strip_prefix("@progress ") {
                        if let Some(msg) = progress_message(json) { bar.set_message(msg); }
                        continue;
                    }
                    if stderr && !text.trim().is_empty() { last_err[role] = text.clone(); }
                    let line = format!("[{}] {text}", roles[role].name);
                    if let Some(f) = logfile.as_mut() { use std::io::Write; let _ = writeln!(f, "{line}"); }
                    bar.suspend(|| eprintln!("{line}"));
                }
                Some(Event::Exited { role, code }) => {
                    if roles[role].restart && code != Some(0) && restarts[role] < RESTARTS && stopping_since.is_none() && !interrupted {
                        restarts[role] += 1;
                        let line = format!("sisl: {} died ({}); restarting it ({}/{RESTARTS})", roles[role].name, describe(code), restarts[role]);
                        if let Some(f) = logfile.as_mut() { use std::io::Write; let _ = writeln!(f, "{line}"); }
                        bar.suspend(|| eprintln!("{line}"));
                        let mut child = spawn(&roles[role], role, respawn.clone())?;
                        signals.pids[role] = child.id().unwrap_or(0);
                        let tx = respawn.clone();
                        children.push(tokio::spawn(async move {
                            let status = child.wait().await;
                            let _ = tx.send(Event::Exited { role, code: status.ok().and_then(|s| s.code()) });
                            child
                        }));
                        continue;
                    }
                    exited[role] = Some(code);
                    if role == clock {
                        // 130: the learner stopped on our signal (Ctrl-C, or another role failed).
                        let ok = code == Some(0) || code == Some(130);
                        if code == Some(130) && early.is_none() { interrupted = true; }
                        if !ok && failure.is_none() {
                            failure = Some(format!("{} failed ({}): {}", roles[role].name, describe(code), last_err[role]));
                        }
                        stopping_since.get_or_insert_with(tokio::time::Instant::now);
                    } else if code != Some(0) && exited[clock].is_none() && early.is_none() && !interrupted {
                        // The clock's own exit may be in flight: its error explains more.
                        early = Some(format!("{} exited early ({}): {}", roles[role].name, describe(code), last_err[role]));
                        stopping_since.get_or_insert_with(tokio::time::Instant::now);
                        signals.send(&exited, |_| true, libc::SIGTERM);
                    }
                }
            },
            _ = &mut ctrl_c, if !interrupted => {
                interrupted = true;
                bar.suspend(|| eprintln!("sisl: interrupted, stopping the roles (the learner writes a final checkpoint)"));
                signals.send(&exited, |i| i == clock, libc::SIGINT);
                stopping_since.get_or_insert_with(tokio::time::Instant::now);
            }
            _ = sigterm.recv(), if !interrupted => {
                interrupted = true;
                signals.send(&exited, |i| i == clock, libc::SIGINT);
                stopping_since.get_or_insert_with(tokio::time::Instant::now);
            }
            _ = async { match deadline { Some(d) => tokio::time::sleep_until(d).await, None => std::future::pending().await } } => {
                bar.suspend(|| eprintln!("sisl: roles did not stop within 15 s; killing them"));
                signals.send(&exited, |_| true, libc::SIGKILL);
                stopping_since = Some(tokio::time::Instant::now() + Duration::from_secs(3600));
            }
        }
    }
    bar.finish_and_clear();
    for c in children {
        let _ = c.await;
    }
    if let Some(f) = failure.or(early) {
        bail!(f);
    }
    Ok(if interrupted { Outcome::Interrupted } else { Outcome::Completed })
}

fn describe(code: Option<i32>) -> String {
    match code {
        Some(c) => format!("exit code {c}"),
        None => "killed by a signal".into(),
    }
}

/// The children's pids, for signals sent while their `Child` handles are being awaited.
struct Signals {
    pids: Vec<u32>,
}

impl Signals {
    /// Sends `sig` to every child still running that `pick` selects.
    fn send(&self, exited: &[Option<Option<i32>>], pick: impl Fn(usize) -> bool, sig: libc::c_int) {
        for (i, &pid) in self.pids.iter().enumerate() {
            if exited[i].is_none() && pick(i) && pid != 0 {
                // SAFETY: plain kill(2) on a child this process started and has not reaped.
                unsafe {
                    libc::kill(pid as libc::pid_t, sig);
                }
            }
        }
    }
}

//! The `sisl-bridge` binary on bad input: one error line and a non-zero exit (this test also makes `cargo test` build the binary `sisl role bridge` launches).
#![allow(clippy::unwrap_used)] // a failed unwrap is a failed test (or benchmark)

use std::process::Command;

fn one_line(out: &std::process::Output) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    err
}

#[test]
fn bad_input_gets_one_line_and_a_nonzero_exit() {
    let bin = env!("CARGO_BIN_EXE_sisl-bridge");
    let out = Command::new(bin).arg("--bogus").output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    one_line(&out);
    let out = Command::new(bin).args(["cfg.toml", "--run", "r1"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "neither --listen nor --connect");
    one_line(&out);
    let out = Command::new(bin).args(["cfg.toml", "--run", "r1", "--listen", "tcp/0.0.0.0:1", "--connect", "tcp/h:1"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "both sides at once");
    let out = Command::new(bin).args(["/nonexistent/config.toml", "--run", "r1", "--listen", "tcp/127.0.0.1:0"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "a config that cannot be read is bad input");
    assert!(one_line(&out).starts_with("error: bridge (learner host): cannot read config /nonexistent/config.toml"));
}

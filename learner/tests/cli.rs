//! The `sisl-learner` binary on bad input: one error line and a non-zero exit (this test also makes `cargo test` build the binary `sisl run` launches).
#![allow(clippy::unwrap_used)] // a failed unwrap is a failed test (or benchmark)

use std::process::Command;

#[test]
fn bad_input_gets_one_line_and_a_nonzero_exit() {
    let bin = env!("CARGO_BIN_EXE_sisl-learner");
    let out = Command::new(bin).args(["c.toml", "--run", "r1"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "missing --out/--actors");
    assert_eq!(String::from_utf8_lossy(&out.stderr).trim().lines().count(), 1);
    let out = Command::new(bin).args(["/nonexistent/c.toml", "--run", "bad/id", "--out", "/tmp", "--actors", "1"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "a config that cannot be read is bad input");
    assert!(err.trim().lines().count() == 1 && err.starts_with("error: learner: ") && err.contains("cannot read config"), "{err}");
}

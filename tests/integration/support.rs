//! Helpers shared by the integration tests: paths to the binary and configs, and running it.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `sisl` binary cargo built for these tests.
pub fn sisl() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sisl"))
}

/// A shipped config file.
pub fn config(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("configs").join(name)
}

/// Runs `sisl` with `args`.
pub fn run(args: &[&str]) -> Output {
    sisl().args(args).output().expect("the sisl binary runs")
}

/// Stderr as text.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Names of the entries of a directory.
pub fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    names
}

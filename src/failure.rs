//! How an error reaches the user: one line, and exit code 2 when the input was at fault (config, flags, files), 1 otherwise.

use std::fmt;

/// Marks an error as the user's input being wrong (exit code 2).
#[derive(Debug)]
pub struct BadInput(pub String);

impl fmt::Display for BadInput {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BadInput {}

/// Wraps anything displayable as a [`BadInput`] error.
pub fn bad_input(message: impl fmt::Display) -> anyhow::Error {
    anyhow::Error::new(BadInput(message.to_string()))
}

/// The run was stopped by Ctrl-C / SIGTERM (exit code 130) after its roles shut down cleanly.
#[derive(Debug)]
pub struct Interrupted;

impl fmt::Display for Interrupted {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("interrupted; the roles stopped and the learner wrote a final checkpoint")
    }
}

impl std::error::Error for Interrupted {}

/// The whole error chain on one line.
pub fn one_line(e: &anyhow::Error) -> String {
    let chain: Vec<String> = e.chain().map(|c| c.to_string()).collect();
    chain.join(": ").replace('\n', " ")
}

/// 2 when any cause is a [`BadInput`], 130 when interrupted, else 1.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    if e.chain().any(|c| c.is::<BadInput>()) {
        2
    } else if e.chain().any(|c| c.is::<Interrupted>()) {
        130
    } else {
        1
    }
}

//! What every binary shares at its edge: parsing the command line (help and version exit 0, a bad flag is one line and exit 2), one `main → run → exit code`, and the error policy — one line on stderr, exit 2 when the input was at fault, 130 when interrupted, 1 otherwise.

use std::fmt;
use std::process::ExitCode;

use crate::ConfigError;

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

/// Stopped by SIGINT/SIGTERM (exit code 130).
#[derive(Debug, thiserror::Error)]
#[error("interrupted")]
pub struct Interrupted;

/// The whole error chain on one line.
pub fn error_line(e: &anyhow::Error) -> String {
    let chain: Vec<String> = e.chain().map(|c| c.to_string()).collect();
    chain.join(": ").replace('\n', " ")
}

/// 2 when any cause is the user's input (a [`BadInput`], or a config that does not load: a
/// [`ConfigError`]), 130 when interrupted, else 1.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    if e.chain().any(|c| c.is::<BadInput>() || c.is::<ConfigError>()) {
        2
    } else if e.chain().any(|c| c.is::<Interrupted>()) {
        130
    } else {
        1
    }
}

/// The `main` of every binary: parses `T` ([`parse_or_exit`]), runs `run`, and turns its result
/// into the exit code of [`exit_code`] with the error on one line — `error: WHO: …`, or
/// `WHO: interrupted` — where WHO is what `who` names the process as (nothing for `sisl`).
pub fn main<T: clap::Parser>(who: impl FnOnce(&T) -> String, run: impl FnOnce(T) -> anyhow::Result<()>) -> ExitCode {
    let args = match parse_or_exit::<T>() {
        Ok(a) => a,
        Err(code) => return code,
    };
    let who = who(&args);
    let prefix = if who.is_empty() { String::new() } else { format!("{who}: ") };
    match run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let code = exit_code(&e);
            if code == 130 && !who.is_empty() {
                eprintln!("{prefix}interrupted");
            } else {
                eprintln!("error: {prefix}{}", error_line(&e));
            }
            ExitCode::from(code)
        }
    }
}

/// Parses the process's arguments into `T`, or says why not and gives the exit code to return.
pub fn parse_or_exit<T: clap::Parser>() -> Result<T, ExitCode> {
    match T::try_parse() {
        Ok(a) => Ok(a),
        Err(e) if !e.use_stderr() => {
            let _ = e.print();
            Err(ExitCode::SUCCESS)
        }
        Err(e) => {
            eprintln!("{}", one_line(&e.render().to_string()));
            Err(ExitCode::from(2))
        }
    }
}

/// What a role process does before its work: keep freed tensor memory in the heap
/// (`sisl_nets::allocator`), answer SIGINT/SIGTERM by a clean stop, and record its spans to
/// `trace` when given (keep the guard alive for the run).
pub fn start_role(trace: Option<&std::path::Path>) -> Option<crate::trace::TraceGuard> {
    sisl_nets::allocator::keep_tensor_memory();
    sisl_protocol::shutdown::install();
    crate::trace::init(trace)
}

/// clap's message as one line: its first, plus the names it lists below when that ends with ':'
/// ("the following required arguments were not provided:" / "  `<CONFIG>`").
pub fn one_line(message: &str) -> String {
    let mut lines = message.lines();
    let first = lines.next().unwrap_or("error: bad command line").trim_end().to_string();
    if !first.ends_with(':') {
        return first;
    }
    let listed: Vec<&str> = lines.map(str::trim).take_while(|l| !l.is_empty()).collect();
    format!("{first} {}", listed.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exit_code_follows_the_cause() {
        assert_eq!(exit_code(&bad_input("x")), 2);
        assert_eq!(exit_code(&anyhow::Error::new(ConfigError("config c.toml: no".into())).context("loading")), 2);
        assert_eq!(exit_code(&anyhow::Error::new(Interrupted).context("while collecting")), 130);
        assert_eq!(exit_code(&anyhow::anyhow!("the actors went away")), 1);
        assert_eq!(error_line(&anyhow::anyhow!("inner\nline").context("outer")), "outer: inner line");
    }

    #[test]
    fn a_listing_message_keeps_what_it_lists() {
        let m = "error: the following required arguments were not provided:\n  <CONFIG>\n\nUsage: sisl run [OPTIONS] [CONFIG]\n";
        assert_eq!(one_line(m), "error: the following required arguments were not provided: <CONFIG>");
        assert_eq!(one_line("error: unexpected argument '--x' found\n\nUsage: …"), "error: unexpected argument '--x' found");
    }
}

//! The `sisl` command line: parses, validates, launches; its exit code is 2 for bad input, 1 for a failed run.

mod cli;
mod commands;
mod failure;
mod grid;
mod launch;
mod plot;
mod stats;
mod supervise;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    sisl_nets::allocator::keep_tensor_memory();
    let cli = match cli::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            eprintln!("{}", sisl_config::cli::one_line(&e.render().to_string()));
            return ExitCode::from(2);
        }
    };
    match commands::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", failure::one_line(&e));
            ExitCode::from(failure::exit_code(&e))
        }
    }
}

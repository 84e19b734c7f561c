//! The `sisl` command line: parses, validates, launches; its exit code is 2 for bad input, 1 for a failed run.

mod cli;
mod commands;
mod grid;
mod launch;
mod plot;
mod stats;
mod study;
mod supervise;
mod sweep;
mod tsne;

use std::process::ExitCode;

fn main() -> ExitCode {
    sisl_config::cli::main(
        |_: &cli::Cli| String::new(),
        |cli| {
            sisl_nets::allocator::keep_tensor_memory();
            commands::run(cli)
        },
    )
}

//! Dispatch of the subcommands.

mod dataset;
mod skills;
mod skills_plot;
mod skills_watch;

use crate::cli::{Cli, Command};

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Dataset(args) => dataset::run(args),
        Command::Skills(args) => skills::run(args),
        Command::SkillsWatch(args) => skills_watch::run(args),
        Command::SkillsPlot(args) => skills_plot::run(args),
    }
}

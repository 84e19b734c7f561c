//! Dispatch of the subcommands.

mod analysed_run;
mod dataset;
mod episode;
mod experiment;
mod meta_test;
mod report;
mod report_compare;
mod report_compute;
mod report_paper;
mod report_reward;
mod resume;
mod role;
mod run;
mod run_cache;
mod skills;
mod skills_evolution;
mod skills_plot;
mod skills_watch;
mod tsne;

use crate::cli::{Cli, Command};

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Dataset(args) => dataset::run(args),
        Command::Run(args) => run::run(args),
        Command::MetaTest(args) => meta_test::run(args),
        Command::Role(args) => role::run(args),
        Command::Experiment(args) => experiment::run_experiment(args),
        Command::Report(args) => report::write_report(&args.dir),
        Command::Skills(args) => skills::run(args),
        Command::SkillsWatch(args) => skills_watch::run(args),
        Command::SkillsPlot(args) => skills_plot::run(args),
        Command::SkillsEvolution(args) => skills_evolution::run(args),
        Command::Tsne(args) => tsne::run(args),
        Command::Episode(args) => episode::run(args),
    }
}

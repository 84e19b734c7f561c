//! `sisl skills`: SPiRL skill pre-training in-process, with the skill-trainer's own code.

use sisl_config::Config;
use sisl_config::cli::bad_input;
use sisl_skill_trainer::run::SkillRunError;
use sisl_skill_trainer::{SkillRunOptions, train_skills};

use crate::cli::SkillsArgs;

pub fn run(args: SkillsArgs) -> anyhow::Result<()> {
    let config = Config::load_with_overrides(&args.config, &args.set).map_err(bad_input)?;
    let opts = SkillRunOptions {
        steps: args.steps,
        checkpoint_every: args.checkpoint_every,
        progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
        publish: args.publish.clone(),
    };
    let s = train_skills(&config, &args.dataset, &args.out, &opts).map_err(|e| match e {
        SkillRunError::Input(m) => bad_input(m),
        SkillRunError::Io(m) => anyhow::anyhow!(m),
    })?;
    println!(
        "trained {} steps in {:.1} s ({:.0} steps/s) on {} windows: held-out reconstruction mse {:.5} (best {:.5}), train {:.5}; run in {}",
        s.steps,
        s.wall_seconds,
        s.steps_per_second,
        s.train_windows,
        s.final_holdout_mse,
        s.best_holdout_mse,
        s.final_train_mse,
        args.out.display()
    );
    Ok(())
}

//! `sisl skills-watch`: subscribes to a run's skill weights and prints each version (with its probe outputs) as a JSON line.

use std::time::{Duration, Instant};

use sisl_config::Config;
use sisl_config::cli::bad_input;
use sisl_skill_trainer::broadcast::SkillReceiver;

use crate::cli::SkillsWatchArgs;

pub fn run(args: SkillsWatchArgs) -> anyhow::Result<()> {
    let config = Config::load_with_overrides(&args.config, &args.set).map_err(bad_input)?;
    let world = config.world.load(&config.base_dir).map_err(bad_input)?;
    let spec = world.spec();
    let cfg = config.skills.model.clone().for_dims(spec.obs_dim, spec.act_dim);
    let mut receiver = SkillReceiver::new(&args.run, &cfg).map_err(bad_input)?;
    eprintln!("listening on {} for {} version(s)", receiver.service, args.count);
    let device = config.skills.device.inference();
    let deadline = Instant::now() + Duration::from_secs_f64(args.timeout.max(0.0));
    let mut got = 0;
    while got < args.count {
        match receiver.try_receive(&device)? {
            Some((version, step, model)) => {
                println!("{}", serde_json::json!({ "version": version, "step": step, "probe": model.probe_outputs() }));
                got += 1;
            }
            None if Instant::now() > deadline => {
                anyhow::bail!(
                    "received {got} of {} versions on {} within {} s ({} rejected)",
                    args.count,
                    receiver.service,
                    args.timeout,
                    receiver.rejected()
                )
            }
            None => std::thread::sleep(Duration::from_millis(5)),
        }
    }
    Ok(())
}

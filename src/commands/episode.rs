//! `sisl episode`: one episode — of a world's oracle (with optional action noise) or recorded by a run's final evaluation — drawn as its path on the maze and, for the ant, a strip of frames of its bodies from the side and from above; for the kitchen, a strip of the arm, the handles and the kettle; for the office, a strip of the desk from above and from the side.

use plotters::prelude::*;
use std::path::Path;

use sisl_config::Config;
use sisl_config::cli::bad_input;
use sisl_config::run_dir::{Pass, RunDir};
use sisl_core::rng::seeded;
use sisl_envs::antmaze::AntMaze;
use sisl_envs::dataset::RecordedEpisodes;
use sisl_envs::{Env, LoadedWorld, NoiseModel, TaskSet};

use crate::cli::EpisodeArgs;
use crate::plot::{self, bodies, maze};

fn task_set(name: &str) -> anyhow::Result<TaskSet> {
    match name {
        "train" => Ok(TaskSet::Train),
        "test" => Ok(TaskSet::Test),
        "offline" => Ok(TaskSet::Offline),
        other => Err(bad_input(format!("--tasks must be train, test or offline, got '{other}'"))),
    }
}

/// The env being stepped: the ant as its own type (so that its bodies can be drawn), any other world through the trait.
fn active<'a>(ant: &'a mut Option<AntMaze>, other: &'a mut Option<Box<dyn Env + Send>>) -> &'a mut dyn Env {
    match (ant, other) {
        (Some(a), _) => a,
        (None, Some(e)) => e.as_mut(),
        (None, None) => unreachable!("run sets one of the two"),
    }
}

/// What is drawn: the path of observations, the ant's bodies every few steps, and the words.
struct Episode {
    title: String,
    path: Vec<Vec<f32>>,
    frames: Vec<Frame>,
    goal: Option<(f64, f64)>,
    /// The simulator's positions at each step, where the world reports them apart from the
    /// observation (the kitchen's, drawn from them).
    states: Vec<Vec<f64>>,
    /// The episode's task.
    set: TaskSet,
    task: usize,
}

/// Every this many steps the ant's bodies are kept for the strip (and at the last step).
const FRAME_EVERY: usize = 25;

pub fn run(args: EpisodeArgs) -> anyhow::Result<()> {
    if args.frames == 0 {
        return Err(bad_input("--frames must be at least 1"));
    }
    if args.out.extension().is_none_or(|e| e != "png") {
        return Err(bad_input(format!("--out {}: the picture is a .png file", args.out.display())));
    }
    let (world, episode) = match (&args.run, &args.config) {
        (Some(run_dir), _) => recorded(&args, run_dir)?,
        (None, Some(config)) => oracle(&args, config)?,
        (None, None) => return Err(bad_input("give a world config or --run RUN_DIR")),
    };
    let on_write = |e: std::io::Error| bad_input(format!("{}: {e}", args.out.display()));
    if let LoadedWorld::Kitchen(w) = &world {
        let frames = plot::kitchen::frames(w, &episode.states, args.frames);
        plot::write_png(&args.out, |file| plot::kitchen::draw_strip(file, &episode.title, &frames), on_write)?;
    } else if let LoadedWorld::Office(w) = &world {
        let task = w.task(episode.set, episode.task).map_err(bad_input)?;
        let frames = plot::office::frames(&task, &episode.path, args.frames);
        plot::write_png(&args.out, |file| plot::office::draw_strip(file, &episode.title, &frames), on_write)?;
    } else {
        let view = maze::MazeView::of(&world).ok_or_else(|| bad_input(format!("episode draws maze worlds only, not {}", world.name())))?;
        plot::write_png(&args.out, |file| draw(&args, &view, &episode, file), on_write)?;
    }
    println!("wrote {}: {}", args.out.display(), episode.title);
    Ok(())
}

fn load_world(config: &Config) -> anyhow::Result<LoadedWorld> {
    config.world.load(&config.base_dir).map_err(|e| bad_input(format!("config {}: {e}", config.path.display())))
}

fn check_task(world: &LoadedWorld, set: TaskSet, task: usize) -> anyhow::Result<()> {
    if task >= world.num_tasks(set) {
        return Err(bad_input(format!("--task {task} is out of range: the {} set has {} tasks", set.name(), world.num_tasks(set))));
    }
    Ok(())
}

/// One episode of the world's oracle under the requested noise.
fn oracle(args: &EpisodeArgs, config_path: &Path) -> anyhow::Result<(LoadedWorld, Episode)> {
    let config = Config::load(config_path).map_err(bad_input)?;
    let world = load_world(&config)?;
    let set = task_set(args.tasks.as_deref().unwrap_or("offline"))?;
    check_task(&world, set, args.task)?;
    let (seed, sigma) = (args.seed.unwrap_or(0), args.noise.unwrap_or(0.0));
    let noise = NoiseModel::gaussian(sigma).map_err(|_| bad_input(format!("--noise must be a number >= 0, got {sigma}")))?;
    let mut ant = match &world {
        LoadedWorld::AntMaze(w) => Some(AntMaze::new(w.clone())),
        _ => None,
    };
    let mut other = if ant.is_none() { Some(world.make_env()) } else { None };
    let env = active(&mut ant, &mut other);
    let spec = world.spec().clone();
    let mut expert = world.make_expert();
    let mut rng = seeded(seed, 7);
    env.reset(set, args.task, seed).map_err(bad_input)?;
    expert.begin(set, args.task, env.observation(), &mut rng).map_err(bad_input)?;
    let mut path = vec![env.observation().to_vec()];
    let mut states: Vec<Vec<f64>> = env.simulator_state().map(|(q, _)| q).into_iter().collect();
    let mut frames: Vec<Frame> = vec![];
    let mut action = vec![0f32; spec.act_dim];
    let mut ret = 0.0;
    let outcome = loop {
        if let Some(a) = ant.as_ref().filter(|a| a.elapsed_steps() % FRAME_EVERY == 0) {
            frames.push((a.elapsed_steps(), a.sim().shapes()));
        }
        let env = active(&mut ant, &mut other);
        if let Some((qpos, qvel)) = env.simulator_state() {
            expert.observe_state(&qpos, &qvel);
        }
        expert.act(env.observation(), &mut action);
        noise.apply(&mut action, &spec.act_low, &spec.act_high, &mut rng);
        let step = env.step(&action);
        path.push(env.observation().to_vec());
        states.extend(env.simulator_state().map(|(q, _)| q));
        ret += step.reward;
        if step.done() {
            break match (&world, step.terminated) {
                (LoadedWorld::Kitchen(_), _) => format!("return {ret} of 4"),
                (LoadedWorld::Office(_), _) => format!("return {ret} of 8"),
                (_, true) => "reached the goal".to_string(),
                (_, false) => "timed out".to_string(),
            };
        }
    };
    let steps = path.len() - 1;
    if let Some(a) = &ant {
        frames.push((a.elapsed_steps(), a.sim().shapes()));
    }
    let title =
        format!("{} oracle, {} task {}, seed {seed}, σ = {sigma}: {outcome} after {steps} steps", world.name(), set.name(), args.task);
    let goal = maze::MazeView::goal(&world, set, args.task);
    Ok((world, Episode { title, path, frames, goal, states, set, task: args.task }))
}

/// An episode a run's final evaluation recorded: its observations replayed into the world for the
/// ant's bodies (an observation is the whole simulator state in the maze worlds).
fn recorded(args: &EpisodeArgs, run_dir: &Path) -> anyhow::Result<(LoadedWorld, Episode)> {
    let dir = RunDir::new(run_dir);
    let config = Config::load(&dir.config()).map_err(|e| bad_input(format!("--run {}: not a run directory ({e})", run_dir.display())))?;
    let world = load_world(&config)?;
    let file = match &args.pass {
        Some(p) if p == "eval" || p == "eval_mean" => dir.recorded_episodes(Pass::Run, p),
        Some(p) => return Err(bad_input(format!("--pass must be eval or eval_mean, got '{p}'"))),
        // Where the run has neither, the sampled pass's file names what is missing.
        None => dir.final_episodes(Pass::Run).unwrap_or_else(|| dir.recorded_episodes(Pass::Run, "eval")),
    };
    if !file.exists() {
        return Err(bad_input(format!(
            "{}: no recorded episodes (the run has not finished its final evaluation, or ran with meta_test.eval_episodes = 0)",
            file.display()
        )));
    }
    let rec = RecordedEpisodes::read(&file).map_err(bad_input)?;
    if rec.world != world.name() || rec.obs_dim != world.spec().obs_dim {
        return Err(bad_input(format!(
            "{}: episodes of {} ({}-D), the run's config is {}",
            file.display(),
            rec.world,
            rec.obs_dim,
            world.name()
        )));
    }
    let set = task_set(&rec.task_set)?;
    check_task(&world, set, args.task)?;
    let (info, obs) = rec.of_task(args.task).ok_or_else(|| {
        let held: Vec<String> = rec.episodes.iter().map(|(i, _)| i.task.to_string()).collect();
        bad_input(format!("{}: no episode of task {} (it holds tasks {})", file.display(), args.task, held.join(", ")))
    })?;
    let path: Vec<Vec<f32>> = obs.chunks_exact(rec.obs_dim).map(<[f32]>::to_vec).collect();
    let mut frames = vec![];
    if let LoadedWorld::AntMaze(w) = &world {
        let mut ant = AntMaze::new(w.clone());
        for (t, o) in path.iter().enumerate().filter(|(t, _)| t % FRAME_EVERY == 0 || *t == info.steps) {
            ant.set_from_observation(o).map_err(|e| bad_input(format!("{}: step {t}: {e}", file.display())))?;
            frames.push((t, ant.sim().shapes()));
        }
    }
    let how = if rec.pass == "eval_mean" { "at each skill's mean" } else { "sampled" };
    let outcome = if info.success { "reached the goal" } else { "timed out" };
    let title = format!(
        "{} {}, final policy {how}, {} task {}: {outcome} after {} steps, return {}",
        world.name(),
        rec.algo,
        set.name(),
        args.task,
        info.steps,
        info.ret
    );
    let goal = maze::MazeView::goal(&world, set, args.task);
    // The kitchen's observation starts with its (noisy) positions: drawn from them.
    let states = match &world {
        LoadedWorld::Kitchen(_) => path.iter().map(|o| o[..sisl_envs::kitchen::physics::NQ].iter().map(|x| *x as f64).collect()).collect(),
        _ => vec![],
    };
    Ok((world, Episode { title, path, frames, goal, states, set, task: args.task }))
}

type Frame = (usize, Vec<bodies::Shape>);

fn draw(args: &EpisodeArgs, view: &maze::MazeView, episode: &Episode, file: &Path) -> anyhow::Result<()> {
    let Episode { title, path, frames, goal, .. } = episode;
    let strip = !frames.is_empty();
    // The map with the title's first part as its caption, a line below it with the outcome, then the strip.
    let (width, height) = if strip { (1600, 1190) } else { (800, 830) };
    {
        let root = BitMapBackend::new(file, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(plot::err)?;
        let (top, bottom) = root.split_vertically(830);
        let (map_area, band) = top.split_vertically(800);
        let (map_area, _) = map_area.split_horizontally(800);
        let (head, outcome) = title.split_once(": ").unwrap_or((title.as_str(), ""));
        let mut chart = maze::maze_chart(&map_area, view, head)?;
        maze::draw_path(&mut chart, view, path, RGBColor(200, 40, 40), 2)?;
        if let Some(g) = goal {
            maze::draw_goal(&mut chart, *g, RGBColor(30, 120, 40))?;
        }
        let line = format!("{outcome}   (red: the path, from its dot; green: the goal)");
        band.draw(&Text::new(line, (40, 6), ("sans-serif", 16))).map_err(plot::err)?;
        if strip {
            // Evenly spaced frames: side view (x, z) above, top view (x, y) below.
            let picks: Vec<usize> = (0..args.frames).map(|k| k * (frames.len() - 1) / args.frames.saturating_sub(1).max(1)).collect();
            let (side, above) = bottom.split_vertically(180);
            for ((cell_side, cell_top), &i) in
                side.split_evenly((1, picks.len())).iter().zip(above.split_evenly((1, picks.len())).iter()).zip(&picks)
            {
                let (step, shapes) = &frames[i];
                let torso = shapes.first().map_or([0.0; 3], |s| s.0);
                bodies::draw_projection(cell_side, shapes, (0, 2), (torso[0], 0.6), 1.2, &format!("step {step}, side"))?;
                bodies::draw_projection(cell_top, shapes, (0, 1), (torso[0], torso[1]), 1.2, "from above")?;
            }
        }
        root.present().map_err(plot::err)?;
    }
    Ok(())
}

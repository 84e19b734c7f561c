//! `sisl episode`: one episode of a world's oracle (with optional action noise), drawn as its path on the maze and, for the ant, a strip of frames of its bodies from the side and from above.

use plotters::prelude::*;
use sisl_config::Config;
use sisl_config::cli::bad_input;
use sisl_core::atomic_file::write_atomic;
use sisl_core::rng::seeded;
use sisl_envs::antmaze::AntMaze;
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

pub fn run(args: EpisodeArgs) -> anyhow::Result<()> {
    let config = Config::load(&args.config).map_err(bad_input)?;
    let world = config.world.load(&config.base_dir).map_err(|e| bad_input(format!("config {}: {e}", config.path.display())))?;
    let set = task_set(&args.tasks)?;
    if args.task >= world.num_tasks(set) {
        return Err(bad_input(format!("--task {} is out of range: the {} set has {} tasks", args.task, set.name(), world.num_tasks(set))));
    }
    if args.frames == 0 {
        return Err(bad_input("--frames must be at least 1"));
    }
    let noise = NoiseModel::gaussian(args.noise).map_err(|_| bad_input(format!("--noise must be a number >= 0, got {}", args.noise)))?;
    let view = maze::MazeView::of(&world).ok_or_else(|| bad_input(format!("episode draws maze worlds only, not {}", world.name())))?;
    if args.out.extension().is_none_or(|e| e != "png") {
        return Err(bad_input(format!("--out {}: the picture is a .png file", args.out.display())));
    }

    let mut ant = match &world {
        LoadedWorld::AntMaze(w) => Some(AntMaze::new(w.clone())),
        _ => None,
    };
    let mut other = if ant.is_none() { Some(world.make_env()) } else { None };
    let env = active(&mut ant, &mut other);
    let spec = world.spec().clone();
    let mut expert = world.make_expert();
    let mut rng = seeded(args.seed, 7);
    env.reset(set, args.task, args.seed).map_err(bad_input)?;
    expert.begin(set, args.task, env.observation(), &mut rng).map_err(bad_input)?;
    let mut path = vec![env.observation().to_vec()];
    let mut frames: Vec<Frame> = vec![];
    let mut action = vec![0f32; spec.act_dim];
    let outcome = loop {
        if let Some(a) = ant.as_ref().filter(|a| a.elapsed_steps() % 25 == 0) {
            frames.push((a.elapsed_steps(), a.sim().shapes()));
        }
        let env = active(&mut ant, &mut other);
        expert.act(env.observation(), &mut action);
        noise.apply(&mut action, &spec.act_low, &spec.act_high, &mut rng);
        let step = env.step(&action);
        path.push(env.observation().to_vec());
        if step.done() {
            break if step.terminated { "reached the goal" } else { "timed out" };
        }
    };
    let steps = path.len() - 1;
    if let Some(a) = &ant {
        frames.push((a.elapsed_steps(), a.sim().shapes()));
    }

    plot::init_fonts();
    // Drawn beside the destination, then moved there whole.
    let file = args.out.with_extension("drawing.png");
    let drawn = draw(&args, &world, &view, &path, &frames, outcome, steps, &file);
    let moved = drawn.and_then(|()| {
        let bytes = std::fs::read(&file)?;
        write_atomic(&args.out, &bytes).map_err(|e| bad_input(format!("{}: {e}", args.out.display())))
    });
    let _ = std::fs::remove_file(&file);
    moved?;
    println!("wrote {}: {outcome} after {steps} steps", args.out.display());
    Ok(())
}

type Frame = (usize, Vec<bodies::Shape>);

#[allow(clippy::too_many_arguments)]
fn draw(
    args: &EpisodeArgs,
    world: &LoadedWorld,
    view: &maze::MazeView,
    path: &[Vec<f32>],
    frames: &[Frame],
    outcome: &str,
    steps: usize,
    file: &std::path::Path,
) -> anyhow::Result<()> {
    let set = &args.tasks;
    let strip = !frames.is_empty();
    let (width, height) = if strip { (1600, 1160) } else { (800, 800) };
    {
        let root = BitMapBackend::new(file, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(plot::err)?;
        let title =
            format!("{} {set} task {}, seed {}, σ = {}: {outcome} after {steps} steps", world.name(), args.task, args.seed, args.noise);
        let (top, bottom) = if strip { root.split_vertically(800) } else { (root.clone(), root.clone()) };
        let (map_area, _) = top.split_horizontally(800);
        let mut chart = maze::maze_chart(&map_area, view, &title)?;
        maze::draw_path(&mut chart, view, path, RGBColor(200, 40, 40), 2)?;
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

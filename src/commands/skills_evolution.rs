//! `sisl skills-evolution RUN_DIR`: the skill versions a SISL run published, side by side (Fig. 8, App. F.2) — π_l under skills from the prior with the same starts and draws, and the best `B_on` trajectories replayed skill by skill, with how far each replay ends from its trajectory's end.

use anyhow::Context;
use plotters::prelude::*;
use sisl_config::cli::bad_input;
use sisl_config::run_dir::{ONLINE_BUFFERS, learner_checkpoint};
use sisl_core::replay::{OnlineTrajectory, load_online_buffers};
use sisl_envs::{LoadedWorld, TaskSet};
use sisl_nets::SkillModel;
use sisl_skill_trainer::rollout::{prior_rollout, replay_trajectory};

use super::analysed_run::AnalysedRun;
use crate::cli::SkillsEvolutionArgs;
use crate::plot::hand_paths::{HandScene, View};
use crate::plot::{self, maze};

/// Prior rollouts per start.
const ROLLOUTS: usize = 2;
/// The data's trajectories are drawn in this grey under the replays.
const DATA: RGBColor = RGBColor(150, 150, 150);

/// A training task's best online trajectory in the run's final `B_on`.
struct Best {
    task: usize,
    trajectory: OnlineTrajectory,
    /// Its observations, the state after its last step included.
    path: Vec<Vec<f32>>,
}

/// The plane the pictures and the end errors are on, built once: the maze's map, or an arm world seen
/// from above (the hand's position: the kitchen's by the arm's kinematics, the office's as observed).
enum Plane {
    Maze(maze::MazeView),
    Hand(HandScene),
}

impl Plane {
    fn of(world: &LoadedWorld) -> anyhow::Result<Plane> {
        match (maze::MazeView::of(world), HandScene::of(world)) {
            (Some(view), _) => Ok(Plane::Maze(view)),
            (None, Some(scene)) => Ok(Plane::Hand(scene)),
            (None, None) => Err(bad_input(format!("skills-evolution draws the mazes, the kitchen and the office, not {}", world.name()))),
        }
    }

    /// Where an observation is: the maze's (across, down), the hand's (x, y).
    fn point(&self, obs: &[f32]) -> [f64; 2] {
        match self {
            Plane::Maze(view) => {
                let (a, d) = view.point(obs);
                [a, d]
            }
            Plane::Hand(scene) => {
                let p = scene.hand(obs);
                [p[0], p[1]]
            }
        }
    }

    /// The distance between two paths' last points.
    fn end_distance(&self, data: &[Vec<f32>], replay: &[Vec<f32>]) -> f64 {
        match (data.last(), replay.last()) {
            (Some(a), Some(b)) => {
                let (a, b) = (self.point(a), self.point(b));
                (a[0] - b[0]).hypot(a[1] - b[1])
            }
            _ => f64::NAN,
        }
    }
}

/// A path to draw and its colour.
type Line<'a> = (&'a Vec<Vec<f32>>, RGBColor);

/// One version's column of the picture.
struct Column {
    caption: String,
    /// (path, colour index)
    prior: Vec<(Vec<Vec<f32>>, usize)>,
    replays: Vec<Vec<Vec<f32>>>,
    /// Mean distance between a replay's end and its trajectory's end.
    end_error: f64,
}

pub fn run(args: SkillsEvolutionArgs) -> anyhow::Result<()> {
    if args.versions == 0 || args.skills == 0 || args.starts == 0 {
        return Err(bad_input("--versions, --skills and --starts must be at least 1"));
    }
    let run = AnalysedRun::open(&args.run_dir)?;
    let plane = Plane::of(&run.world)?;
    let best = best_online(&run, args.best)?;
    let versions = run.spread_versions(args.versions);
    let mut columns = Vec::with_capacity(versions.len());
    for (version, file) in &versions {
        let model = run.skills(file)?;
        let caption = run.version_caption(*version);
        // The same draws for every version: differences are the skills'.
        run.device.seed(args.seed);
        let prior = prior_paths(&run, &model, &args)?;
        let replays = best.iter().map(|b| replay(&run, &model, b)).collect::<anyhow::Result<Vec<_>>>()?;
        let errors: Vec<f64> = best.iter().zip(&replays).map(|(b, r)| plane.end_distance(&b.path, r)).collect();
        let end_error = errors.iter().sum::<f64>() / errors.len().max(1) as f64;
        if best.is_empty() {
            println!("{caption}: {} prior rollouts", prior.len());
        } else {
            let online = best.iter().filter(|b| !b.trajectory.is_offline()).count();
            println!(
                "{caption}: the best B_on trajectories of {} tasks ({online} online) replayed end {end_error:.3} from their own ends (mean)",
                best.len()
            );
        }
        columns.push(Column { caption, prior, replays, end_error });
    }
    let out = run.dir.path().join("plots");
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let file = out.join("skills_evolution.png");
    plot::write_png(&file, |f| draw(f, &run, &plane, &args, &columns, &best), |e| anyhow::anyhow!("cannot write {}: {e}", file.display()))?;
    println!("wrote {} ({} versions of {})", file.display(), columns.len(), run.versions.len());
    Ok(())
}

/// The best trajectory of `n` training tasks in the learner checkpoint's `B_on` (by its ranking, of
/// at least a skill's length, online where the task has one, else one of the offline data it started
/// from): online ones first, the longest first (the most skills to replay). None when the run kept
/// no `B_on`.
fn best_online(run: &AnalysedRun, n: usize) -> anyhow::Result<Vec<Best>> {
    let file = learner_checkpoint(run.dir.path()).join(ONLINE_BUFFERS);
    if n == 0 || !run.info.algo.refines_skills() || !file.exists() {
        return Ok(vec![]);
    }
    let spec = run.world.spec();
    let horizon = run.config.skills.model.horizon;
    let tasks = run.world.num_tasks(TaskSet::Train);
    let buffers = load_online_buffers(&file, tasks, run.config.sisl.online_capacity, spec.obs_dim, spec.act_dim).map_err(bad_input)?;
    let mut best: Vec<Best> = buffers
        .iter()
        .enumerate()
        .filter_map(|(task, b)| {
            // Kept best first: the first online one, else the first offline one.
            let t = b.trajectories().iter().filter(|t| t.len() >= horizon).min_by_key(|t| t.is_offline())?;
            Some((task, t.clone()))
        })
        .map(|(task, trajectory)| {
            let mut path: Vec<Vec<f32>> = trajectory.states.chunks_exact(spec.obs_dim).map(<[f32]>::to_vec).collect();
            if !trajectory.next_state.is_empty() {
                path.push(trajectory.next_state.clone());
            }
            Best { task, trajectory, path }
        })
        .collect();
    best.sort_by(|a, b| {
        (a.trajectory.is_offline().cmp(&b.trajectory.is_offline()))
            .then(b.trajectory.len().cmp(&a.trajectory.len()))
            .then(a.task.cmp(&b.task))
    });
    best.truncate(n);
    Ok(best)
}

/// π_l under prior skills: `ROLLOUTS` rollouts from each of `--starts` start cells of the maze, or
/// `--starts` episodes from an arm world's reset pose.
fn prior_paths(run: &AnalysedRun, model: &SkillModel, args: &SkillsEvolutionArgs) -> anyhow::Result<Vec<(Vec<Vec<f32>>, usize)>> {
    let mut env = run.world.make_env();
    let starts: Vec<(usize, usize)> = match &run.world {
        LoadedWorld::Kitchen(_) | LoadedWorld::Office(_) => (0..args.starts).map(|e| (e % env.num_tasks(TaskSet::Offline), e)).collect(),
        LoadedWorld::Maze2d(_) | LoadedWorld::AntMaze(_) => {
            maze::distinct_start_tasks(&run.world, args.starts).into_iter().enumerate().flat_map(|(i, t)| [(t, i); ROLLOUTS]).collect()
        }
    };
    let mut paths = Vec::with_capacity(starts.len());
    for (k, (task, colour)) in starts.into_iter().enumerate() {
        env.reset(TaskSet::Offline, task, k as u64).map_err(bad_input)?;
        paths.push((prior_rollout(model, env.as_mut(), args.skills, &run.device), colour));
    }
    Ok(paths)
}

/// A best trajectory replayed with the version's q and π_l: from its first state in the mazes, from
/// its episode's reset in the arm worlds (where every episode starts, and an observation cannot set the
/// state: the office's reset is the trajectory's own, its spawn drawn from the same seed).
fn replay(run: &AnalysedRun, model: &SkillModel, best: &Best) -> anyhow::Result<Vec<Vec<f32>>> {
    let mut env = run.world.make_env();
    env.reset(TaskSet::Train, best.task, best.trajectory.episode).map_err(bad_input)?;
    if !matches!(run.world, LoadedWorld::Kitchen(_) | LoadedWorld::Office(_)) {
        env.set_from_observation(&best.path[0]).map_err(bad_input)?;
    }
    Ok(replay_trajectory(model, env.as_mut(), &best.trajectory.states, &best.trajectory.actions, &run.device))
}

fn draw(
    file: &std::path::Path,
    run: &AnalysedRun,
    plane: &Plane,
    args: &SkillsEvolutionArgs,
    columns: &[Column],
    best: &[Best],
) -> anyhow::Result<()> {
    let rows = if best.is_empty() { 1 } else { 2 };
    let (w, h) = match plane {
        Plane::Hand(_) => (560, 440),
        Plane::Maze(_) => (460, 480),
    };
    let root = BitMapBackend::new(file, ((w * columns.len()).max(900) as u32, (h * rows + 116) as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(plot::err)?;
    let mut lines = vec![
        format!("{} {} seed {}: the skills by version", run.world.name(), run.info.algo.name(), run.config.run.seed),
        format!("top: π_l with z ~ p(z|s), {} skills a rollout, the same draws for every version", args.skills),
    ];
    if !best.is_empty() {
        lines.push(format!(
            "bottom: B_on's best trajectory of the {} training tasks whose best is longest (grey; online where there is one, with its goal)",
            best.len()
        ));
        lines.push("replayed with z = q's mean on each window; e = mean distance between the replay's end and the data's".into());
    }
    let head_height = 20 + 24 * lines.len();
    let (head, body) = root.split_vertically(head_height as u32);
    for (k, line) in lines.iter().enumerate() {
        let size = if k == 0 { 20 } else { 15 };
        head.draw(&Text::new(line.clone(), (12, 10 + 24 * k as i32), ("sans-serif", size))).map_err(plot::err)?;
    }
    // The panels keep their size; a narrow figure (one version) leaves the header room on the right.
    let (body, _) = body.split_horizontally((w * columns.len()) as u32);
    let panels = body.split_evenly((rows, columns.len()));
    for (c, column) in columns.iter().enumerate() {
        let mut sets: Vec<(String, Vec<Line>)> =
            vec![(format!("{}: prior skills", column.caption), column.prior.iter().map(|(p, i)| (p, plot::palette(*i))).collect())];
        if !best.is_empty() {
            let mut lines: Vec<_> = best.iter().map(|b| (&b.path, DATA)).collect();
            lines.extend(column.replays.iter().enumerate().map(|(i, r)| (r, plot::palette(i))));
            sets.push((format!("{}: replays, e = {:.2}", column.caption, column.end_error), lines));
        }
        for (r, (caption, lines)) in sets.into_iter().enumerate() {
            let area = &panels[r * columns.len() + c];
            match plane {
                Plane::Maze(view) => {
                    let mut chart = maze::maze_chart(area, view, &caption)?;
                    if r == 1 {
                        // An offline trajectory was not going to the task's goal: no goal for it.
                        for (i, b) in best.iter().enumerate().filter(|(_, b)| !b.trajectory.is_offline()) {
                            if let Some(g) = maze::MazeView::goal(&run.world, TaskSet::Train, b.task) {
                                maze::draw_goal(&mut chart, g, plot::palette(i))?;
                            }
                        }
                    }
                    for (path, colour) in lines {
                        maze::draw_path(&mut chart, view, path, colour, 2)?;
                    }
                }
                Plane::Hand(scene) => {
                    let hand: Vec<_> = lines.into_iter().map(|(p, colour)| (scene.path(p), colour)).collect();
                    let hand: Vec<_> = hand.iter().map(|(p, colour)| (p.as_slice(), *colour)).collect();
                    scene.draw_view(area, View::Above, &caption, &hand)?;
                }
            }
        }
    }
    root.present().map_err(plot::err)?;
    Ok(())
}

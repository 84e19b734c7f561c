//! `sisl tsne RUN_DIR`: t-SNE pictures of a run's latents (App. F.3, F.4) — skills z (q's mean on held-out offline windows under the first and newest skill versions, and z ~ π_h as the run acted) coloured by what the skill did, and task latents e (q_e's mean over contexts) coloured by task, beside another run's.

use anyhow::Context;
use burn::tensor::{Tensor, TensorData};
use sisl_config::cli::bad_input;
use sisl_envs::office::env::OBS_HANDLE;
use sisl_envs::office::tasks::OBJECTS;
use sisl_envs::{LoadedWorld, TaskSet};
use sisl_learner::checkpoint_contexts::CheckpointContexts;
use sisl_skill_trainer::{Windows, run::load_dataset};

use super::analysed_run::{AnalysedRun, spread};
use crate::cli::TsneArgs;
use crate::plot::{self, scatter::ScatterPanel};
use crate::tsne::{TsneSettings, embed, nearest_neighbour_agreement};

/// A skill's label is "still" below this share of a maze cell's width of displacement.
const STILL: f64 = 0.1;
/// A kitchen skill works on the subtask whose goal distance it cut most, if by more than this.
const WORKED_ON: f64 = 0.05;
/// An office skill moved the object it carried farthest (or the drawer's front), if farther than this (m).
const MOVED: f64 = 0.02;

/// Latents with their labels: `dim` numbers per point.
struct Latents {
    values: Vec<f32>,
    dim: usize,
    labels: Vec<usize>,
}

pub fn run(args: TsneArgs) -> anyhow::Result<()> {
    if args.context_rows == Some(0) {
        return Err(bad_input("--context-rows must be at least 1"));
    }
    if args.points < 20 || args.iterations == 0 || args.perplexity.is_nan() || args.perplexity <= 0.0 {
        return Err(bad_input("--points must be at least 20, --iterations at least 1 and --perplexity positive"));
    }
    let run = AnalysedRun::open(&args.run_dir)?;
    let compare = args.compare.as_deref().map(AnalysedRun::open).transpose()?;
    if let Some(other) = &compare
        && other.world.name() != run.world.name()
    {
        return Err(bad_input(format!("--compare: a run on {}, this one is on {}", other.world.name(), run.world.name())));
    }
    let settings = TsneSettings { perplexity: args.perplexity, iterations: args.iterations, seed: args.seed, ..Default::default() };
    let names = label_names(&run.world);
    let out = run.dir.path().join("plots");
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;

    // Skills: q on held-out offline windows under the first and newest versions, then π_h's own.
    let mut panels = Vec::new();
    let windows = HeldOutWindows::read(&run, args.points)?;
    for (version, file) in spread(&run.versions, 2) {
        let latents = windows.latents(&run, &file)?;
        panels.extend(panel(format!("q(z | offline window), {}", run.version_caption(version)), &latents, &settings)?);
    }
    let contexts = read_contexts(&run)?;
    if let Some(ctx) = &contexts {
        let latents = acted_latents(&run, ctx, args.points);
        panels.extend(panel(format!("z ~ π_h as acted, the newest {} steps", latents.labels.len()), &latents, &settings)?);
    }
    if panels.is_empty() {
        return Err(bad_input(format!("{}: too few skill latents for perplexity {}", args.run_dir.display(), args.perplexity)));
    }
    write_points(&out.join("tsne_skills.csv"), &panels, Some(&names))?;
    let file = out.join("tsne_skills.png");
    let title = format!(
        "{} {} seed {}: skill latents z, coloured by what the skill did",
        run.world.name(),
        run.info.algo.name(),
        run.config.run.seed
    );
    plot::write_png(
        &file,
        |f| plot::scatter::draw_scatter(f, &title, &panels, Some(&names)),
        |e| anyhow::anyhow!("cannot write {}: {e}", file.display()),
    )?;
    println!("wrote {}", file.display());

    // Tasks: e per context of each training task, for this run and the compared one.
    let mut panels = Vec::new();
    let compared = match &compare {
        Some(other) => Some((other, read_contexts(other)?)),
        None => None,
    };
    for (r, ctx) in std::iter::once((&run, contexts.as_ref())).chain(compared.as_ref().map(|(o, c)| (*o, c.as_ref()))) {
        let Some(ctx) = ctx else {
            println!("{}: no task encoder in a {} run: no task latents", r.dir.path().display(), r.info.algo.name());
            continue;
        };
        let rows = ctx.enc.iter().map(|b| b.len()).sum::<usize>() as f64 / ctx.enc.len().max(1) as f64;
        println!(
            "{}: the contexts' source, the encoder buffers: {rows:.0} transitions per task on average, {:.2} % of them rewarded",
            r.dir.path().display(),
            100.0 * ctx.rewarded_share()
        );
        let latents = task_latents(ctx, args.points, args.context_rows, args.seed);
        panels.extend(panel(
            format!("{} seed {}: e = q_e's mean per context", r.info.algo.name(), r.config.run.seed),
            &latents,
            &settings,
        )?);
    }
    if !panels.is_empty() {
        write_points(&out.join("tsne_tasks.csv"), &panels, None)?;
        let file = out.join("tsne_tasks.png");
        let title = format!("{}: task latents e of the training tasks, one colour per task", run.world.name());
        plot::write_png(
            &file,
            |f| plot::scatter::draw_scatter(f, &title, &panels, None),
            |e| anyhow::anyhow!("cannot write {}: {e}", file.display()),
        )?;
        println!("wrote {}", file.display());
    }
    Ok(())
}

/// The embedded points beside the picture, for replotting: `panel,label,x,y` (the label a name
/// where the labels have names, else the task index).
fn write_points(file: &std::path::Path, panels: &[ScatterPanel], names: Option<&[String]>) -> anyhow::Result<()> {
    let mut text = String::from("panel,label,x,y\n");
    for p in panels {
        for (xy, &l) in p.points.iter().zip(&p.labels) {
            let label = names.and_then(|n| n.get(l).cloned()).unwrap_or_else(|| l.to_string());
            text.push_str(&format!("\"{}\",{label},{},{}\n", p.caption.replace('"', "'"), xy[0], xy[1]));
        }
    }
    sisl_core::atomic_file::write_atomic(file, text.as_bytes()).with_context(|| format!("writing {}", file.display()))
}

/// Embeds `latents`, captioned with how often a point's nearest neighbour (in the latent space
/// itself) shares its label; `None` (and a line saying so) for too few points for the perplexity.
fn panel(caption: String, latents: &Latents, settings: &TsneSettings) -> anyhow::Result<Option<ScatterPanel>> {
    let n = latents.labels.len();
    if n as f64 <= 3.0 * settings.perplexity {
        println!("{caption}: {n} points are too few for perplexity {}: not drawn", settings.perplexity);
        return Ok(None);
    }
    let agreement = nearest_neighbour_agreement(&latents.values, latents.dim, &latents.labels);
    let e = embed(&latents.values, n, latents.dim, settings).map_err(bad_input)?;
    println!("{caption}: {n} points, nearest neighbour of the same label {:.0} %, KL {:.3}", 100.0 * agreement, e.kl);
    Ok(Some(ScatterPanel {
        caption: format!("{caption} · 1-NN {:.0} %", 100.0 * agreement),
        points: e.points,
        labels: latents.labels.clone(),
    }))
}

/// The learner checkpoint of a SiMPL or SISL run; `None` for SPiRL (no task encoder) or a run
/// without a checkpoint.
fn read_contexts(run: &AnalysedRun) -> anyhow::Result<Option<CheckpointContexts>> {
    if !run.info.algo.meta_trains() || !run.dir.learner_state().exists() {
        return Ok(None);
    }
    let tasks = run.world.num_tasks(TaskSet::Train);
    CheckpointContexts::read(&run.config, run.dir.path(), run.world.spec().obs_dim, tasks).map(Some).map_err(bad_input)
}

/// Up to `n` evenly spaced held-out windows of the run's dataset, each labelled by what it did,
/// read once for every skill version's q.
struct HeldOutWindows {
    states: Vec<f32>,
    actions: Vec<f32>,
    labels: Vec<usize>,
}

impl HeldOutWindows {
    fn read(run: &AnalysedRun, n: usize) -> anyhow::Result<Self> {
        let ds = load_dataset(&run.config, &run.info.dataset).map_err(|e| bad_input(e.to_string()))?;
        let (h, od) = (run.config.skills.model.horizon, ds.obs_dim);
        let windows = Windows::new(&ds, h, run.config.skills.holdout_fraction, run.config.skills.seed).map_err(bad_input)?;
        let starts = windows.holdout_starts(n);
        let (states, actions) = windows.gather(&starts);
        let labels = starts
            .iter()
            .enumerate()
            .map(|(k, &t)| {
                skill_label(&run.world, &states[k * h * od..(k * h + 1) * od], &ds.next_observations[(t + h - 1) * od..(t + h) * od])
            })
            .collect();
        Ok(HeldOutWindows { states, actions, labels })
    }

    /// q's mean on every window under the skills in `file`.
    fn latents(&self, run: &AnalysedRun, file: &std::path::Path) -> anyhow::Result<Latents> {
        let model = run.skills(file)?;
        let cfg = model.config();
        let n = self.labels.len();
        let states = Tensor::<3>::from_data(TensorData::new(self.states.clone(), [n, cfg.horizon, cfg.state_dim]), &run.device);
        let actions = Tensor::<3>::from_data(TensorData::new(self.actions.clone(), [n, cfg.horizon, cfg.action_dim]), &run.device);
        let values = model.encode(states, actions).mean.into_data().try_into_vec::<f32>().map_err(|e| anyhow::anyhow!("{e:?}"))?;
        Ok(Latents { values, dim: cfg.z_dim, labels: self.labels.clone() })
    }
}

/// z of up to `n` high-level steps of the RL buffers (the newest of each task in turn), labelled by
/// what each did from s to s'.
fn acted_latents(run: &AnalysedRun, ctx: &CheckpointContexts, n: usize) -> Latents {
    let (sd, zd) = (ctx.layout.state, ctx.layout.z);
    let per_task = n.div_ceil(ctx.rl.len().max(1));
    let (mut values, mut labels) = (Vec::new(), Vec::new());
    for buffer in &ctx.rl {
        let rows = buffer.newest(per_task);
        for row in rows.chunks_exact(ctx.layout.width()) {
            values.extend_from_slice(&row[sd..sd + zd]);
            labels.push(skill_label(&run.world, &row[..sd], &row[sd + zd + 2..]));
        }
    }
    values.truncate(n * zd);
    labels.truncate(n);
    Latents { values, dim: zd, labels }
}

/// e = q_e's mean for `n / tasks` (at least 5) contexts of each training task (from the newest
/// `newest` rows of its buffer where given), labelled by task.
fn task_latents(ctx: &CheckpointContexts, n: usize, newest: Option<usize>, seed: u64) -> Latents {
    let tasks = ctx.enc.len();
    let per_task = (n / tasks.max(1)).max(5);
    let mut rng = sisl_core::rng::seeded(seed, 0x75ee);
    let (mut values, mut labels, mut dim) = (Vec::new(), Vec::new(), 0);
    for task in 0..tasks {
        for e in ctx.task_latents(task, per_task, newest, &mut rng) {
            dim = e.len();
            values.extend(e);
            labels.push(task);
        }
    }
    Latents { values, dim, labels }
}

/// The names of [`skill_label`]'s labels in a world.
fn label_names(world: &LoadedWorld) -> Vec<String> {
    match world {
        LoadedWorld::Kitchen(k) => k.model.subtasks.iter().map(|s| s.name.clone()).chain(["none (arm only)".to_string()]).collect(),
        LoadedWorld::Office(_) => OBJECTS
            .iter()
            .map(|o| format!("moved {o}"))
            .chain(["opened the drawer", "closed the drawer", "none (arm only)"].map(String::from))
            .collect(),
        LoadedWorld::Maze2d(_) | LoadedWorld::AntMaze(_) => {
            ["right", "up-right", "up", "up-left", "left", "down-left", "down", "down-right", "still"].map(String::from).to_vec()
        }
    }
}

/// What a skill did from observation `start` to `end`: in a maze the direction it moved on the
/// map (8 sectors, or still); in the kitchen the subtask it brought closest to its goal, if any; in the
/// office what it moved farthest, an object or the drawer (opening or closing it), if anything.
fn skill_label(world: &LoadedWorld, start: &[f32], end: &[f32]) -> usize {
    if let LoadedWorld::Office(_) = world {
        return office_label(start, end);
    }
    if let LoadedWorld::Kitchen(k) = world {
        let m = &k.model;
        let cut = |i: usize| {
            sisl_envs::kitchen::tasks::OrderedCredit::goal_distance(m, i, |j| start[j] as f64)
                - sisl_envs::kitchen::tasks::OrderedCredit::goal_distance(m, i, |j| end[j] as f64)
        };
        let best = (0..m.subtasks.len()).max_by(|&a, &b| cut(a).total_cmp(&cut(b)));
        return match best {
            Some(i) if cut(i) > WORKED_ON => i,
            _ => m.subtasks.len(),
        };
    }
    let (Some(view), cell) = (plot::maze::MazeView::of(world), cell_size(world)) else { return 8 };
    let (a, b) = (view.point(start), view.point(end));
    // The page's up is the chart's decreasing `down` coordinate.
    let (dx, dy) = (b.0 - a.0, a.1 - b.1);
    if dx.hypot(dy) < STILL * cell {
        return 8;
    }
    let sector = (dy.atan2(dx) / std::f64::consts::FRAC_PI_4).round() as i64;
    sector.rem_euclid(8) as usize
}

/// [`skill_label`] in the office: the object (0–6) that moved farthest, the drawer opened (7) or closed
/// (8) if its handle moved farther, else none (9).
fn office_label(start: &[f32], end: &[f32]) -> usize {
    let moved = |i: usize| (0..3).map(|k| (end[7 * i + k] - start[7 * i + k]) as f64).map(|d| d * d).sum::<f64>().sqrt();
    let (object, distance) = (0..OBJECTS.len()).map(|i| (i, moved(i))).max_by(|a, b| a.1.total_cmp(&b.1)).unwrap_or((0, 0.0));
    let drawer = (end[OBS_HANDLE] - start[OBS_HANDLE]) as f64;
    if drawer.abs() > MOVED && drawer.abs() >= distance {
        OBJECTS.len() + usize::from(drawer < 0.0)
    } else if distance > MOVED {
        object
    } else {
        OBJECTS.len() + 2
    }
}

/// The width of a maze cell in observation units.
fn cell_size(world: &LoadedWorld) -> f64 {
    match world {
        LoadedWorld::AntMaze(w) => w.frame.cell_size,
        _ => 1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_office_skill_is_labelled_by_what_it_moved_farthest() {
        let start = vec![0.0f32; 76];
        let moved = |k: usize, by: f32| {
            let mut end = start.clone();
            end[k] += by;
            end
        };
        assert_eq!(office_label(&start, &moved(7 * 2 + 2, 0.05)), 2, "pepsi1 lifted");
        assert_eq!(office_label(&start, &moved(7 * 6, -0.03)), 6, "pepsi2 pushed");
        assert_eq!(office_label(&start, &moved(OBS_HANDLE, 0.06)), 7, "the drawer opened");
        assert_eq!(office_label(&start, &moved(OBS_HANDLE, -0.06)), 8, "the drawer closed");
        assert_eq!(office_label(&start, &moved(7 * 3, 0.01)), 9, "under 2 cm: the arm only");
        // An object carried in an opening drawer moves with it: the drawer, when it moved as far.
        let mut both = moved(OBS_HANDLE, 0.06);
        both[7 * 4] += 0.06;
        assert_eq!(office_label(&start, &both), 7);
        let configs = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
        let office = sisl_envs::office::OfficeWorld::load(&Default::default(), &configs).unwrap();
        let names = label_names(&LoadedWorld::Office(office));
        assert_eq!((names.len(), names[2].as_str(), names[9].as_str()), (10, "moved pepsi1", "none (arm only)"));
    }
}

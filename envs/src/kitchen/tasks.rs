//! Kitchen task lists (`subtask1,…,subtask4` CSVs of subtask names, in the order they must be done) and SiMPL's ordered credit: a subtask counts when it is done and every subtask before it in the remaining list is done too.

use std::path::Path;

use super::model::KitchenModel;
use crate::EnvError;
use crate::env::TaskLists;
use crate::grid::tasks::TaskFiles;

/// Subtasks per task.
pub const SUBTASKS_PER_TASK: usize = 4;

/// One task: four distinct subtasks (indices into the model's), in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct KitchenTask {
    pub subtasks: [usize; SUBTASKS_PER_TASK],
}

/// The three task lists of the kitchen.
pub type KitchenTasks = TaskLists<KitchenTask>;

impl KitchenTasks {
    /// Reads the three lists (paths relative to `base_dir`), each name checked against `model`.
    pub fn load(base_dir: &Path, files: &TaskFiles, model: &KitchenModel) -> Result<Self, EnvError> {
        TaskLists::read(base_dir, files, |text, path| parse(text, path, model))
    }
}

fn parse(text: &str, path: &Path, model: &KitchenModel) -> Result<Vec<KitchenTask>, EnvError> {
    let bad = |line: usize, m: String| EnvError::malformed(path, format!("line {line}: {m}"));
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let header: Vec<String> = (1..=SUBTASKS_PER_TASK).map(|k| format!("subtask{k}")).collect();
    match lines.next() {
        Some((_, h)) if h.split(',').map(str::trim).eq(header.iter().map(String::as_str)) => {}
        _ => return Err(EnvError::malformed(path, format!("the header must be {}", header.join(",")))),
    }
    let mut tasks = Vec::new();
    for (i, line) in lines {
        let names: Vec<&str> = line.split(',').map(str::trim).collect();
        if names.len() != SUBTASKS_PER_TASK {
            return Err(bad(i + 1, format!("{} subtasks, a task has {SUBTASKS_PER_TASK}", names.len())));
        }
        let mut subtasks = [0; SUBTASKS_PER_TASK];
        for (k, name) in names.iter().enumerate() {
            let known: Vec<&str> = model.subtasks.iter().map(|t| t.name.as_str()).collect();
            subtasks[k] =
                model.subtask(name).ok_or_else(|| bad(i + 1, format!("unknown subtask '{name}' (the kitchen's: {})", known.join(", "))))?;
            if subtasks[..k].contains(&subtasks[k]) {
                return Err(bad(i + 1, format!("subtask '{name}' appears twice in one task")));
            }
        }
        tasks.push(KitchenTask { subtasks });
    }
    if tasks.is_empty() {
        return Err(EnvError::malformed(path, "no tasks"));
    }
    Ok(tasks)
}

/// The subtasks of an episode's task still to be credited, and the ordered rule that credits them.
#[derive(Debug, Clone, PartialEq)]
pub struct OrderedCredit {
    remaining: Vec<usize>,
}

impl OrderedCredit {
    pub fn new(task: &KitchenTask) -> Self {
        OrderedCredit { remaining: task.subtasks.to_vec() }
    }

    /// How far subtask `k`'s entries of a state (`at(i)`: its qpos entry i) are from their goal values
    /// (Euclidean over the entries); done below the model's completion distance.
    pub fn goal_distance(model: &KitchenModel, k: usize, at: impl Fn(usize) -> f64) -> f64 {
        let t = &model.subtasks[k];
        t.indices.iter().zip(&t.goal).map(|(&i, g)| (at(i) - g).powi(2)).sum::<f64>().sqrt()
    }

    /// Whether subtask `k` is done in observation `obs`: within the completion distance.
    pub fn done_in(model: &KitchenModel, k: usize, obs: &[f32]) -> bool {
        Self::goal_distance(model, k, |i| obs[i] as f64) < model.completion_threshold
    }

    /// Credits, in order, the remaining subtasks done in `obs` up to the first one that is not, removes
    /// them, and returns how many (the step's reward).
    pub fn credit(&mut self, model: &KitchenModel, obs: &[f32]) -> usize {
        let n = self.remaining.iter().take_while(|&&k| Self::done_in(model, k, obs)).count();
        self.remaining.drain(..n);
        n
    }

    /// Every subtask credited: the episode is over.
    pub fn finished(&self) -> bool {
        self.remaining.is_empty()
    }

    /// The subtasks still to be credited, in order.
    pub fn remaining(&self) -> &[usize] {
        &self.remaining
    }
}

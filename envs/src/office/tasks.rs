//! Office task lists (`subtask1,subtask2,subtask3` CSVs of `object:organiser`) and the subtask sequence a task expands to: pick and place for the tray and the container, drawer open, pick, place, drawer closed for the drawer — +1 each, in order.

use std::path::Path;

use crate::EnvError;
use crate::env::TaskLists;
use crate::grid::tasks::TaskFiles;

/// The seven objects in the observation's order, as the task lists name them (roboverse's `eraser`,
/// `shed`, `pepsi_bottle`, `gatorade`, `eraser_2`, `shed_2`, `pepsi_bottle_2`).
pub const OBJECTS: [&str; 7] = ["eraser1", "shed1", "pepsi1", "gatorade", "eraser2", "shed2", "pepsi2"];

/// Where an object goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Organiser {
    Tray,
    Container,
    Drawer,
}

impl Organiser {
    pub const ALL: [Organiser; 3] = [Organiser::Tray, Organiser::Container, Organiser::Drawer];

    pub fn name(self) -> &'static str {
        match self {
            Organiser::Tray => "tray",
            Organiser::Container => "container",
            Organiser::Drawer => "drawer",
        }
    }
}

/// Pairs per task.
pub const PAIRS_PER_TASK: usize = 3;

/// One task: three (object, organiser) pairs with distinct objects, in order; at most one drawer pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct OfficeTask {
    pub pairs: [(usize, Organiser); PAIRS_PER_TASK],
}

/// One rewarded step of a task.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Subtask {
    /// Object lifted above the pick height near the hand.
    Pick(usize),
    /// Object down within the place radius of the organiser's target point.
    Place(usize, Organiser),
    DrawerOpen,
    DrawerClosed,
}

impl OfficeTask {
    /// The rewarded subtasks in order (SISL's `generate_tasks`): 2 per tray or container pair, 4 for
    /// the drawer pair — 8 for every task of the lists.
    pub fn subtasks(&self) -> Vec<Subtask> {
        let mut out = Vec::with_capacity(8);
        for &(object, organiser) in &self.pairs {
            if organiser == Organiser::Drawer {
                out.extend([Subtask::DrawerOpen, Subtask::Pick(object), Subtask::Place(object, organiser), Subtask::DrawerClosed]);
            } else {
                out.extend([Subtask::Pick(object), Subtask::Place(object, organiser)]);
            }
        }
        out
    }
}

/// The three task lists of the office.
pub type OfficeTasks = TaskLists<OfficeTask>;

impl OfficeTasks {
    /// Reads the three lists (paths relative to `base_dir`).
    pub fn load(base_dir: &Path, files: &TaskFiles) -> Result<Self, EnvError> {
        TaskLists::read(base_dir, files, parse)
    }
}

/// Parses one task list; every problem names its line.
pub fn parse(text: &str, path: &Path) -> Result<Vec<OfficeTask>, EnvError> {
    let bad = |line: usize, m: String| EnvError::malformed(path, format!("line {line}: {m}"));
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let header: Vec<String> = (1..=PAIRS_PER_TASK).map(|k| format!("subtask{k}")).collect();
    match lines.next() {
        Some((_, h)) if h.split(',').map(str::trim).eq(header.iter().map(String::as_str)) => {}
        _ => return Err(EnvError::malformed(path, format!("the header must be {}", header.join(",")))),
    }
    let mut tasks = Vec::new();
    for (i, line) in lines {
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if cells.len() != PAIRS_PER_TASK {
            return Err(bad(i + 1, format!("{} subtasks, a task has {PAIRS_PER_TASK} (object:organiser each)", cells.len())));
        }
        let mut pairs = [(0, Organiser::Tray); PAIRS_PER_TASK];
        for (k, cell) in cells.iter().enumerate() {
            let (object, organiser) = cell.split_once(':').ok_or_else(|| bad(i + 1, format!("'{cell}' is not object:organiser")))?;
            let o = OBJECTS
                .iter()
                .position(|n| *n == object.trim())
                .ok_or_else(|| bad(i + 1, format!("unknown object '{}' (the office's: {})", object.trim(), OBJECTS.join(", "))))?;
            let g = Organiser::ALL
                .iter()
                .copied()
                .find(|g| g.name() == organiser.trim())
                .ok_or_else(|| bad(i + 1, format!("unknown organiser '{}' (tray, container, drawer)", organiser.trim())))?;
            if pairs[..k].iter().any(|&(p, _)| p == o) {
                return Err(bad(i + 1, format!("object '{}' appears twice in one task", OBJECTS[o])));
            }
            pairs[k] = (o, g);
        }
        if pairs.iter().filter(|(_, g)| *g == Organiser::Drawer).count() > 1 {
            return Err(bad(i + 1, "more than one drawer subtask: the drawer opens and closes once per task".into()));
        }
        tasks.push(OfficeTask { pairs });
    }
    if tasks.is_empty() {
        return Err(EnvError::malformed(path, "no tasks"));
    }
    Ok(tasks)
}

//! Maze task lists: goal CSVs and offline (start, goal) pair CSVs, each cell checked against the layout and every goal planned from its start.

use std::path::Path;

use super::layout::MazeLayout;
use super::planner::plan_path;
use crate::env::TaskLists;
use crate::{EnvError, TaskSet};

/// One maze task: reach the goal cell from the start cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct MazeTask {
    pub start: [i64; 2],
    pub goal: [i64; 2],
}

/// The three task lists of a maze world.
pub type MazeTasks = TaskLists<MazeTask>;

impl MazeTasks {
    /// Reads the three lists (paths relative to `base_dir`; train and test goals start at `start`)
    /// and checks that every goal can be reached from its start: an unreachable one is an error
    /// naming its file.
    pub fn load(base_dir: &Path, files: &TaskFiles<'_>, start: [i64; 2], layout: &MazeLayout, discount: f64) -> Result<Self, EnvError> {
        let tasks = MazeTasks {
            train: load_goals(&base_dir.join(files.train), start, layout)?,
            test: load_goals(&base_dir.join(files.test), start, layout)?,
            offline: load_pairs(&base_dir.join(files.offline), layout)?,
        };
        for (set, file) in [(TaskSet::Train, files.train), (TaskSet::Test, files.test), (TaskSet::Offline, files.offline)] {
            for t in tasks.get(set) {
                plan_path(layout, t.start, t.goal, discount).map_err(|e| EnvError::malformed(base_dir.join(file), e.to_string()))?;
            }
        }
        Ok(tasks)
    }
}

/// The three task files of a maze world, as its config names them.
#[derive(Debug, Clone, Copy)]
pub struct TaskFiles<'a> {
    pub train: &'a str,
    pub test: &'a str,
    pub offline: &'a str,
}

/// Parses a CSV of integers with the exact `header`; returns the rows.
fn parse_int_csv(text: &str, path: &Path, header: &str) -> Result<Vec<Vec<i64>>, EnvError> {
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    match lines.next() {
        Some((_, h)) if h.trim() == header => {}
        Some((_, h)) => return Err(EnvError::malformed(path, format!("header is '{}', expected '{header}'", h.trim()))),
        None => return Err(EnvError::malformed(path, "empty file")),
    }
    let width = header.split(',').count();
    let mut rows = Vec::new();
    for (i, line) in lines {
        let fields: Result<Vec<i64>, _> = line.split(',').map(|f| f.trim().parse::<i64>()).collect();
        match fields {
            Ok(f) if f.len() == width => rows.push(f),
            _ => return Err(EnvError::malformed(path, format!("line {}: expected {width} integers, got '{}'", i + 1, line.trim()))),
        }
    }
    if rows.is_empty() {
        return Err(EnvError::malformed(path, "no rows after the header"));
    }
    Ok(rows)
}

fn check_free(layout: &MazeLayout, cell: [i64; 2], path: &Path, what: &str) -> Result<(), EnvError> {
    if layout.is_free(cell[0], cell[1]) {
        Ok(())
    } else {
        Err(EnvError::malformed(path, format!("{what} cell ({}, {}) is not a free cell of the layout", cell[0], cell[1])))
    }
}

/// Reads a goal list (`row,col`); every task starts at `start`.
pub fn load_goals(path: &Path, start: [i64; 2], layout: &MazeLayout) -> Result<Vec<MazeTask>, EnvError> {
    let text = std::fs::read_to_string(path).map_err(|source| EnvError::Read { path: path.into(), source })?;
    let rows = parse_int_csv(&text, path, "row,col")?;
    check_free(layout, start, path, "start")?;
    rows.into_iter()
        .map(|r| {
            let goal = [r[0], r[1]];
            check_free(layout, goal, path, "goal")?;
            Ok(MazeTask { start, goal })
        })
        .collect()
}

/// Reads a (start, goal) pair list (`start_row,start_col,goal_row,goal_col`).
pub fn load_pairs(path: &Path, layout: &MazeLayout) -> Result<Vec<MazeTask>, EnvError> {
    let text = std::fs::read_to_string(path).map_err(|source| EnvError::Read { path: path.into(), source })?;
    let rows = parse_int_csv(&text, path, "start_row,start_col,goal_row,goal_col")?;
    rows.into_iter()
        .map(|r| {
            let task = MazeTask { start: [r[0], r[1]], goal: [r[2], r[3]] };
            check_free(layout, task.start, path, "start")?;
            check_free(layout, task.goal, path, "goal")?;
            Ok(task)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_errors_name_the_line() {
        let p = Path::new("goals.csv");
        let err = parse_int_csv("row,col\n1,2\n3,x\n", p, "row,col").unwrap_err().to_string();
        assert!(err.contains("line 3"), "{err}");
        assert!(parse_int_csv("x,y\n1,2\n", p, "row,col").is_err());
        assert!(parse_int_csv("row,col\n", p, "row,col").is_err());
        assert_eq!(parse_int_csv("row,col\n1,2\n\n", p, "row,col").unwrap(), vec![vec![1, 2]]);
    }
}

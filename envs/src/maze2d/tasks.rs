//! Maze2D task lists: goal CSVs and offline (start, goal) pair CSVs, each cell checked against the layout.

use std::path::Path;

use super::layout::MazeLayout;
use crate::{EnvError, TaskSet};

/// One Maze2D task: reach the goal cell from the start cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct MazeTask {
    pub start: [i64; 2],
    pub goal: [i64; 2],
}

/// The three task lists of the world.
#[derive(Debug, Clone, PartialEq)]
pub struct MazeTasks {
    pub train: Vec<MazeTask>,
    pub test: Vec<MazeTask>,
    pub offline: Vec<MazeTask>,
}

impl MazeTasks {
    /// The list of a task set.
    pub fn get(&self, set: TaskSet) -> &[MazeTask] {
        match set {
            TaskSet::Train => &self.train,
            TaskSet::Test => &self.test,
            TaskSet::Offline => &self.offline,
        }
    }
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

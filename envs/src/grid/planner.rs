//! Grid planning for the maze oracles: tabular Q-iteration toward the goal cell and the greedy path it implies.

use super::layout::MazeLayout;
use crate::EnvError;

/// D4RL gridcraft's action order (NOOP, UP, DOWN, LEFT, RIGHT); ties go to the earlier one.
const MOVES: [[i64; 2]; 5] = [[0, 0], [0, -1], [0, 1], [-1, 0], [1, 0]];

/// The cells the greedy policy of a converged grid Q-iteration visits from `start` to `goal`
/// (`start` excluded, `goal` last; empty when they coincide).
///
/// Reward 1 in the goal cell, moves into walls stay put, discount `discount`. The iteration runs
/// until no new cell gains value — so the value always reaches the start, unlike D4RL's fixed 50
/// iterations — and an unreachable goal is an error, never a hang.
pub fn plan_path(layout: &MazeLayout, start: [i64; 2], goal: [i64; 2], discount: f64) -> Result<Vec<[i64; 2]>, EnvError> {
    let unreachable = || EnvError::Unreachable { start_row: start[0], start_col: start[1], goal_row: goal[0], goal_col: goal[1] };
    if !layout.is_free(start[0], start[1]) || !layout.is_free(goal[0], goal[1]) {
        return Err(unreachable());
    }
    let cols = layout.cols() as i64;
    let idx = |c: [i64; 2]| (c[0] * cols + c[1]) as usize;
    let next = |c: [i64; 2], m: [i64; 2]| {
        let n = [c[0] + m[0], c[1] + m[1]];
        if layout.is_free(n[0], n[1]) { n } else { c }
    };
    let cells: Vec<[i64; 2]> =
        (0..layout.rows() as i64).flat_map(|r| (0..cols).map(move |c| [r, c])).filter(|c| layout.is_free(c[0], c[1])).collect();
    let q = |values: &[f64], c: [i64; 2], m: [i64; 2]| {
        let reward = if c == goal { 1.0 } else { 0.0 };
        reward + discount * values[idx(next(c, m))]
    };
    let mut values = vec![0.0; layout.rows() * layout.cols()];
    let mut reached = 0;
    for _ in 0..=cells.len() + 1 {
        let updated: Vec<f64> = cells.iter().map(|&c| MOVES.iter().map(|&m| q(&values, c, m)).fold(f64::MIN, f64::max)).collect();
        for (c, v) in cells.iter().zip(updated) {
            values[idx(*c)] = v;
        }
        let now = cells.iter().filter(|c| values[idx(**c)] > 0.0).count();
        if now == reached {
            break;
        }
        reached = now;
    }
    if values[idx(start)] <= 0.0 {
        return Err(unreachable());
    }
    let mut path = Vec::new();
    let mut cell = start;
    while cell != goal {
        if path.len() > cells.len() {
            return Err(unreachable());
        }
        let mut best = (f64::MIN, cell);
        for m in MOVES {
            let v = q(&values, cell, m);
            if v > best.0 {
                best = (v, next(cell, m));
            }
        }
        cell = best.1;
        path.push(cell);
    }
    Ok(path)
}

/// Steps from every cell to `goal` over 4-connected free cells (breadth-first from the goal, as
/// SISL's AntMaze controller searches); `None` for walls and cells that cannot reach it. Row-major.
pub fn distances_to(layout: &MazeLayout, goal: [i64; 2]) -> Vec<Option<u32>> {
    let cols = layout.cols() as i64;
    let mut dist = vec![None; layout.rows() * layout.cols()];
    if !layout.is_free(goal[0], goal[1]) {
        return dist;
    }
    let mut queue = std::collections::VecDeque::from([goal]);
    dist[(goal[0] * cols + goal[1]) as usize] = Some(0);
    while let Some(c) = queue.pop_front() {
        let d = dist[(c[0] * cols + c[1]) as usize].unwrap_or(0);
        for m in &MOVES[1..] {
            let n = [c[0] + m[0], c[1] + m[1]];
            if layout.is_free(n[0], n[1]) && dist[(n[0] * cols + n[1]) as usize].is_none() {
                dist[(n[0] * cols + n[1]) as usize] = Some(d + 1);
                queue.push_back(n);
            }
        }
    }
    dist
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn layout(text: &str) -> MazeLayout {
        MazeLayout::parse(text, Path::new("test")).unwrap()
    }

    #[test]
    fn shortest_path_around_a_wall() {
        let l = layout("#####\n#OOO#\n###O#\n#OOO#\n#####\n");
        let path = plan_path(&l, [1, 1], [3, 1], 0.99).unwrap();
        assert_eq!(path, vec![[1, 2], [1, 3], [2, 3], [3, 3], [3, 2], [3, 1]]);
    }

    #[test]
    fn breadth_first_distances_agree_with_the_planned_path() {
        let l = layout("#####\n#OOO#\n###O#\n#OOO#\n#####\n");
        let d = distances_to(&l, [3, 1]);
        let at = |r: usize, c: usize| d[r * 5 + c];
        assert_eq!(at(1, 1), Some(plan_path(&l, [1, 1], [3, 1], 0.99).unwrap().len() as u32));
        assert_eq!((at(3, 1), at(2, 3), at(0, 0), at(2, 1)), (Some(0), Some(3), None, None));
    }

    #[test]
    fn same_cell_is_an_empty_path() {
        let l = layout("###\n#O#\n###\n");
        assert!(plan_path(&l, [1, 1], [1, 1], 0.99).unwrap().is_empty());
    }

    #[test]
    fn unreachable_goal_is_an_error() {
        let l = layout("#####\n#O#O#\n#####\n");
        let err = plan_path(&l, [1, 1], [1, 3], 0.99).unwrap_err();
        assert!(matches!(err, EnvError::Unreachable { .. }), "{err}");
        assert!(plan_path(&l, [1, 1], [0, 0], 0.99).is_err());
    }

    #[test]
    fn long_corridor_beyond_fifty_cells_is_planned() {
        // A 1×60 corridor: D4RL's 50 iterations would leave the start at value 0.
        let inner = "O".repeat(60);
        let text = format!("{}\n#{inner}#\n{}\n", "#".repeat(62), "#".repeat(62));
        let l = layout(&text);
        assert_eq!(plan_path(&l, [1, 1], [1, 60], 0.99).unwrap().len(), 59);
    }
}

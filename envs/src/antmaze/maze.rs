//! AntMaze's maze in world coordinates: cell centres, the cell of a position, and the wall boxes (D4RL `maze_env.py`).

use super::physics::WallBox;
use crate::grid::MazeLayout;

/// How maze cells map to the world: cell (r, c) is centred at ((c − c₀)·s, (r − r₀)·s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MazeFrame {
    pub cell_size: f64,
    pub origin_cell: [i64; 2],
}

impl MazeFrame {
    /// World (x, y) of a cell's centre.
    pub fn centre(&self, cell: [i64; 2]) -> [f64; 2] {
        [(cell[1] - self.origin_cell[1]) as f64 * self.cell_size, (cell[0] - self.origin_cell[0]) as f64 * self.cell_size]
    }

    /// The cell (row, col) a world (x, y) lies in.
    pub fn cell_of(&self, pos: [f64; 2]) -> [i64; 2] {
        let s = self.cell_size;
        [((pos[1] + s / 2.0) / s).floor() as i64 + self.origin_cell[0], ((pos[0] + s / 2.0) / s).floor() as i64 + self.origin_cell[1]]
    }

    /// The layout's wall cells as boxes `height` tall standing on the floor, merged into few
    /// blocks (the union is D4RL's one box per wall cell).
    pub fn walls(&self, layout: &MazeLayout, height: f64) -> Vec<WallBox> {
        let s = self.cell_size;
        layout
            .wall_blocks()
            .iter()
            .map(|b| {
                let centre_cell = [b.row as f64 + (b.rows as f64 - 1.0) / 2.0, b.col as f64 + (b.cols as f64 - 1.0) / 2.0];
                WallBox {
                    centre: [
                        (centre_cell[1] - self.origin_cell[1] as f64) * s,
                        (centre_cell[0] - self.origin_cell[0] as f64) * s,
                        height / 2.0,
                    ],
                    half: [b.cols as f64 * s / 2.0, b.rows as f64 * s / 2.0, height / 2.0],
                }
            })
            .collect()
    }
}

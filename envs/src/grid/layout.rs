//! A maze grid: parsing the layout file, cell queries, and the wall cells merged into few boxes for the physics.

use std::path::Path;

use crate::EnvError;

/// A maze grid of (row, col) cells; each world maps cells to its own coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct MazeLayout {
    rows: usize,
    cols: usize,
    wall: Vec<bool>,
}

/// An axis-aligned block of wall cells `rows × cols` in cell units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallBlock {
    pub row: usize,
    pub col: usize,
    pub rows: usize,
    pub cols: usize,
}

impl MazeLayout {
    /// Parses a layout: one line per row, `#` wall, `O` or `G` free (`G` is D4RL's goal-tile artefact).
    /// The grid must be rectangular and enclosed by walls, so the ball can never leave it.
    pub fn parse(text: &str, path: &Path) -> Result<Self, EnvError> {
        let lines: Vec<&str> = text.lines().map(str::trim_end).filter(|l| !l.is_empty()).collect();
        if lines.len() < 3 {
            return Err(EnvError::malformed(path, "a layout needs at least 3 rows"));
        }
        let cols = lines[0].chars().count();
        let mut wall = Vec::with_capacity(lines.len() * cols);
        for (r, line) in lines.iter().enumerate() {
            if line.chars().count() != cols {
                return Err(EnvError::malformed(path, format!("row {r} has {} cells, row 0 has {cols}", line.chars().count())));
            }
            for (c, ch) in line.chars().enumerate() {
                wall.push(match ch {
                    '#' => true,
                    'O' | 'G' => false,
                    other => {
                        return Err(EnvError::malformed(
                            path,
                            format!("row {r} column {c}: unknown cell '{other}' (use '#' for a wall, 'O' for free)"),
                        ));
                    }
                });
            }
        }
        let layout = MazeLayout { rows: lines.len(), cols, wall };
        for r in 0..layout.rows {
            for c in 0..layout.cols {
                let border = r == 0 || c == 0 || r + 1 == layout.rows || c + 1 == layout.cols;
                if border && !layout.wall[r * cols + c] {
                    return Err(EnvError::malformed(path, format!("border cell ({r}, {c}) is free: the maze must be enclosed by walls")));
                }
            }
        }
        Ok(layout)
    }

    /// Reads and parses a layout file.
    pub fn load(path: &Path) -> Result<Self, EnvError> {
        let text = std::fs::read_to_string(path).map_err(|source| EnvError::Read { path: path.into(), source })?;
        Self::parse(&text, path)
    }

    pub fn rows(&self) -> usize {
        self.rows
    }

    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Whether cell (row, col) exists and is free.
    pub fn is_free(&self, row: i64, col: i64) -> bool {
        row >= 0
            && col >= 0
            && (row as usize) < self.rows
            && (col as usize) < self.cols
            && !self.wall[row as usize * self.cols + col as usize]
    }

    /// Number of free cells.
    pub fn free_cells(&self) -> usize {
        self.wall.iter().filter(|w| !**w).count()
    }

    /// The cells as a row-major flag grid (`true` = wall).
    pub fn wall_grid(&self) -> &[bool] {
        &self.wall
    }

    /// The wall cells as few rectangles: maximal horizontal runs, stacked downwards while the
    /// cells below are walls too. The union equals the union of the unit wall boxes, with no
    /// internal seams for the ball to catch on.
    pub fn wall_blocks(&self) -> Vec<WallBlock> {
        let mut used = vec![false; self.wall.len()];
        let mut blocks = Vec::new();
        let at = |r: usize, c: usize| r * self.cols + c;
        for r in 0..self.rows {
            let mut c = 0;
            while c < self.cols {
                if !self.wall[at(r, c)] || used[at(r, c)] {
                    c += 1;
                    continue;
                }
                let mut width = 0;
                while c + width < self.cols && self.wall[at(r, c + width)] && !used[at(r, c + width)] {
                    width += 1;
                }
                let mut height = 1;
                'grow: while r + height < self.rows {
                    for k in 0..width {
                        if !self.wall[at(r + height, c + k)] || used[at(r + height, c + k)] {
                            break 'grow;
                        }
                    }
                    height += 1;
                }
                for dr in 0..height {
                    for k in 0..width {
                        used[at(r + dr, c + k)] = true;
                    }
                }
                blocks.push(WallBlock { row: r, col: c, rows: height, cols: width });
                c += width;
            }
        }
        blocks
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout(text: &str) -> MazeLayout {
        MazeLayout::parse(text, Path::new("test")).unwrap()
    }

    #[test]
    fn blocks_cover_exactly_the_walls() {
        let l = layout("#####\n#O#O#\n#OOO#\n##O##\n#####\n");
        let mut covered = vec![0u8; l.rows * l.cols];
        for b in l.wall_blocks() {
            for r in b.row..b.row + b.rows {
                for c in b.col..b.col + b.cols {
                    covered[r * l.cols + c] += 1;
                }
            }
        }
        for (i, w) in l.wall.iter().enumerate() {
            assert_eq!(covered[i], u8::from(*w), "cell {i}");
        }
    }

    #[test]
    fn rejects_open_border_ragged_rows_and_unknown_cells() {
        assert!(MazeLayout::parse("###\n#OO\n###\n", Path::new("t")).is_err());
        assert!(MazeLayout::parse("###\n#O##\n###\n", Path::new("t")).is_err());
        assert!(MazeLayout::parse("###\n#x#\n###\n", Path::new("t")).is_err());
    }

    #[test]
    fn free_cell_queries() {
        let l = layout("###\n#G#\n###\n");
        assert!(l.is_free(1, 1));
        assert!(!l.is_free(0, 1));
        assert!(!l.is_free(-1, 1));
        assert!(!l.is_free(1, 7));
        assert_eq!(l.free_cells(), 1);
    }
}

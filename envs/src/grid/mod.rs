//! Maze grids shared by Maze2D and AntMaze: the layout file, the task lists and the cell planner.

pub mod layout;
pub mod planner;
pub mod tasks;

pub use layout::{MazeLayout, WallBlock};
pub use planner::{distances_to, plan_path};
pub use tasks::{MazeTask, MazeTasks, TaskFiles};

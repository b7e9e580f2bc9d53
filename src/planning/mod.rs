//! Planning: the obstacle distance grid (`Distances` stage), A* over the grid and path
//! simplification (`Plan` stage), plus the benchmarks that check them: the course's A*
//! test suite and the Moving AI optimal-length problems.

pub mod astar;
pub mod grid_search;
pub mod obstacle_distance;
pub mod open_list;
pub mod passability;
pub mod simplify;
pub mod widest;

pub mod plugin;

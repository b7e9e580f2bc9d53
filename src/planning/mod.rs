//! Planning: the obstacle distance grid (`Distances` stage), A* over the grid and path
//! simplification (`Plan` stage).

pub mod astar;
pub mod course_suite;
pub mod grid_search;
pub mod movingai;
pub mod obstacle_distance;
pub mod passability;
pub mod simplify;

//! Exploration: frontiers of the known map and the choice of where to go next
//! (`Explore` stage).

pub mod frontier;

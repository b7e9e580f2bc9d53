//! Exploration: frontiers of the known map and the choice of where to go next
//! (`Explore` stage).

pub mod config;
pub mod explorer;
pub mod frontier;
pub mod plugin;
pub mod progress;
pub mod state;

pub use explorer::{ExplorationConfig, ExplorationState, Explorer};

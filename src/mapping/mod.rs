//! Mapping: the log-odds occupancy grid, how scans change it, and what is derived
//! from it (distance transforms, ray casts). Runs in the `Map` and `Distances` stages.

pub mod bresenham;
pub mod config;
pub mod distance_grid;
pub mod grid;
pub mod growth;
pub mod log_odds;
pub mod map_file;
pub mod map_io;
pub mod ray_lanes;
pub mod ray_march;
pub mod raycast;
pub mod ros_map;
pub mod scan_inserter;
pub mod update_gate;

pub use grid::{Cell, GridGeometry, OccupancyGrid};
pub use scan_inserter::ScanInsertConfig;
pub mod plugin;

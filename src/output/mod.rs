//! Run outputs: trajectories (TUM), map files, the map picture and metrics.

pub mod coverage;
pub mod files;
pub mod localization_csv;
pub mod metrics;
pub mod record;
pub mod render;
pub mod report;
pub mod tum;

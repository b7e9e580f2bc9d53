//! Run outputs: trajectories (TUM), map files, the map picture and metrics.

pub mod coverage;
pub mod localization;
pub mod metrics;
pub mod record;
pub mod render;
pub mod tum;

//! Run outputs: trajectories (TUM), map files, the map picture, metrics, `slam.log`, and
//! the stack's state in the course's LCM messages (`course_lcm`, also for `--lcm`).

pub mod course_lcm;
pub mod coverage;
pub mod files;
pub mod localization_csv;
pub mod metrics;
pub mod one_clock;
pub mod record;
pub mod render;
pub mod report;
pub mod slam_log;
pub mod tum;

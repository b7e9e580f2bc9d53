//! The replay source: recorded logs (LCM, CARMEN, RON) fed into the same schedule as
//! the simulator.

pub mod carmen;
mod carmen_lines;
pub mod carmen_stream;
pub mod course_channels;
pub mod lcm_codec;
#[cfg(test)]
mod lcm_fingerprint;
pub mod lcm_lidar;
pub mod lcm_log;
pub mod lcm_log_io;
pub mod lcm_slam_types;
pub mod lcm_types;
pub mod plugin;
pub mod recording;
pub mod relations;
pub mod retime;
pub mod stream;
pub mod synthetic_odometry;

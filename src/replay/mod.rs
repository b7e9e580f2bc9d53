//! The replay source: recorded logs (LCM, CARMEN, RON) fed into the same schedule as
//! the simulator.

pub mod carmen;
mod carmen_lines;
pub mod carmen_quantised;
pub mod carmen_stream;
pub mod carmen_times;
pub mod open;
pub mod plugin;
pub mod recording;
pub mod retime;
pub mod stream;
pub mod synthetic_odometry;

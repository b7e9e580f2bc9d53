//! LCM, as the MBot course speaks it: the message encoding, the course's message types
//! and channels, and the event-log files. Replay reads logs with it; the hardware
//! plugin records with it; `botlab run` and `replay` write `slam.log` with it, and with
//! `--lcm` publish live over its UDP multicast transport (`udpm`).

pub mod channels;
pub mod codec;
#[cfg(test)]
mod fingerprint;
pub mod lidar;
pub mod log;
pub mod log_io;
pub mod mbot2024;
pub mod profile;
pub mod slam_types;
pub mod types;
pub mod udpm;
pub mod udpm_receiver;
pub mod udpm_sender;

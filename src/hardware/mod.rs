//! The real robot as a source: the MBot control board and the RPLidar A1 over serial.
//!
//! Pure codecs (`mbot_frame`, `mbot_messages`, `rplidar`, `lidar_turns`,
//! `encoder_odometry`) know no I/O and are unit-tested on the protocol document's
//! vectors (`../shared/docs/hardware-protocols.md`).

pub mod encoder_odometry;
pub mod lidar_turns;
pub mod mbot_frame;
pub mod mbot_messages;
pub mod rplidar;

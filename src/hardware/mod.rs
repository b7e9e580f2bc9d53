//! The real robot as a source: the MBot control board and the RPLidar A1 over serial.
//!
//! Pure codecs (`mbot_frame`, `mbot_topics`, `mbot_messages`, `rplidar`, `rplidar_stream`, `lidar_turns`,
//! `encoder_odometry`, `safety`'s watchdog) know no I/O and are unit-tested on the
//! protocol document's vectors (`../shared/docs/hardware-protocols.md`). One thread
//! per serial port (`board_link`, `lidar_link`) talks to the devices and sends what it
//! received to the schedule over a crossbeam channel; `plugin` adapts that to the
//! `Sense` and `Actuate` stages; `recorder` writes every received message to an LCM
//! log. `lcm_link` takes the inputs from LCM and sends the command there instead, beside
//! the stock serial server and lidar driver (`botlab robot --over-lcm`). `fake` holds a
//! fake board and lidar on pseudo-terminals, and a fake stock robot on LCM, for the
//! tests.

pub mod board_link;
pub mod config;
pub mod encoder_odometry;
pub mod fake;
pub mod lcm_link;
pub mod lidar_link;
pub mod lidar_turns;
pub mod mbot_frame;
pub mod mbot_messages;
pub mod mbot_topics;
pub mod plugin;
pub mod ports;
pub mod recorder;
pub mod rplidar;
pub mod rplidar_stream;
pub mod safety;

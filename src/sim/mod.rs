//! The simulator source: a true world, a differential-drive MBot, wheel odometry with
//! noise and a simulated RPLidar A1. It only produces sensor data (`Sense` stage) and
//! consumes velocity commands (`Actuate` stage).

pub mod arena_gen;
mod arena_shapes;
pub mod building_config;
mod building_furnish;
pub mod building_gen;
pub mod diff_drive;
pub mod faults;
pub mod lidar_sim;
pub mod plugin;
pub mod simulator;
pub mod wheel_odometry;
pub mod world;

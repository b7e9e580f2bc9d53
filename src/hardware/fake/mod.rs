//! Fake devices for tests: a control board and an RPLidar on pseudo-terminal pairs,
//! driven by the simulator's world and robot model (`world`), behaving as the protocol
//! document says the firmware and the lidar do. [`FakeRig`] plugs in both next to one
//! world and gives a [`HardwareConfig`] whose ports point at them.

pub mod board;
pub mod lidar;
pub mod pty;
pub mod stock_lcm;
pub mod world;

use std::path::PathBuf;

use self::board::FakeBoard;
use self::lidar::FakeLidar;
use self::world::FakeWorld;
use super::config::HardwareConfig;
use crate::geometry::Pose2;
use crate::sim::diff_drive::RobotConfig;
use crate::sim::lidar_sim::LidarConfig;
use crate::sim::wheel_odometry::OdometryNoiseConfig;
use crate::sim::world::World;

/// How to build a rig.
#[derive(Clone, Debug)]
pub struct RigConfig {
    /// The true world.
    pub world: World,
    /// The true start pose.
    pub start: Pose2,
    /// The robot model.
    pub robot: RobotConfig,
    /// The wheel odometry's errors.
    pub odometry_noise: OdometryNoiseConfig,
    /// The lidar (beams per turn, period, noise).
    pub lidar: LidarConfig,
    /// The board's loop rate, Hz (firmware: 25 in v1.2.0, 220 at HEAD).
    pub board_hz: f64,
    /// Seed of the world's, the board's and the lidar's randomness.
    pub seed: u64,
}

impl RigConfig {
    /// The physics of this rig, running.
    pub fn start_world(&self) -> Result<FakeWorld, String> {
        FakeWorld::start(
            self.world.clone(),
            self.start,
            self.robot,
            self.odometry_noise,
            self.seed,
        )
    }
}

/// A world with a fake board and a fake lidar plugged in.
pub struct FakeRig {
    /// The lidar (drop it first: it reads the world).
    pub lidar: FakeLidar,
    /// The board.
    pub board: FakeBoard,
    /// The world.
    pub world: FakeWorld,
    /// The folder of the port links.
    pub dir: PathBuf,
}

impl FakeRig {
    /// Starts the world and plugs both devices in under a scratch folder named `name`.
    pub fn start(name: &str, cfg: &RigConfig) -> Result<Self, String> {
        let dir = pty::link_dir(name);
        let world = cfg.start_world()?;
        let board = FakeBoard::start(
            dir.join("mbot_lcm"),
            cfg.board_hz,
            world.handle(),
            cfg.seed + 1,
        )
        .map_err(|e| format!("fake board: {e}"))?;
        let lidar = FakeLidar::start(dir.join("rplidar"), cfg.lidar, world.handle(), cfg.seed + 2)
            .map_err(|e| format!("fake lidar: {e}"))?;
        Ok(Self {
            lidar,
            board,
            world,
            dir,
        })
    }

    /// A robot config for this rig: its ports, the robot model, the true start.
    pub fn robot_config(&self, cfg: &RigConfig) -> HardwareConfig {
        HardwareConfig {
            board_port: self.dir.join("mbot_lcm").display().to_string(),
            lidar_port: self.dir.join("rplidar").display().to_string(),
            robot: cfg.robot,
            start: cfg.start,
            ..Default::default()
        }
    }
}

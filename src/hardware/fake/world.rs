//! The physical world behind the fake devices: the simulator's world and robot model,
//! stepped on the wall clock by a thread of its own (200 Hz), under the wheel command
//! the fake board applies. The fake lidar measures it, the fake board reads its wheel
//! odometry and encoder counts. Times are Unix seconds (the Pi's clock), so the true
//! track lines up with the robot's estimates.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::geometry::{Pose2, StampedPose, interpolate_track};
use crate::sensor::VelocityCommand;
use crate::sim::diff_drive::RobotConfig;
use crate::sim::lidar_sim::LidarConfig;
use crate::sim::simulator::Simulator;
use crate::sim::wheel_odometry::OdometryNoiseConfig;
use crate::sim::world::World;

/// Counts per wheel revolution of the fake encoders (MBot Classic: 48 × 78).
pub const COUNTS_PER_REV: f64 = 3744.0;

/// The state the physics thread advances.
#[derive(Debug)]
pub struct WorldState {
    sim: Simulator,
    /// The wheel command the board applies now (after its filter).
    pub command: VelocityCommand,
    /// Unix time of simulated time 0, s.
    pub t0_s: f64,
    /// The true pose track, Unix seconds.
    pub truth: Vec<StampedPose>,
    /// Raw encoder counts, left and right (the right motor is mirrored: it counts
    /// down rolling forward).
    pub ticks: [f64; 2],
}

impl WorldState {
    /// The wheel odometry (with the simulator's noise), odometry frame.
    pub fn odometry(&self) -> Pose2 {
        self.sim.odometry().pose
    }

    /// Unix time of the latest true pose, s.
    pub fn latest_s(&self) -> f64 {
        self.t0_s + self.sim.time_s()
    }

    /// Collision episodes so far.
    pub fn collisions(&self) -> u64 {
        self.sim.collision_count()
    }

    /// The robot model.
    pub fn robot(&self) -> &RobotConfig {
        self.sim.robot_config()
    }
}

/// The world, its thread, and a copy of the walls for the lidar.
pub struct FakeWorld {
    state: Arc<Mutex<WorldState>>,
    walls: Arc<World>,
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<()>>,
}

impl FakeWorld {
    /// Starts the physics at `start` in `world`.
    pub fn start(
        world: World,
        start: Pose2,
        robot: RobotConfig,
        odometry_noise: OdometryNoiseConfig,
        seed: u64,
    ) -> Result<Self, String> {
        // The simulator's own lidar is not used (the fake lidar streams beams as they
        // are measured); one beam a turn keeps its cost nil.
        let lidar = LidarConfig {
            beams_per_turn: 1,
            ..Default::default()
        };
        let walls = Arc::new(world.clone());
        let sim = Simulator::new(world, start, robot, odometry_noise, lidar, seed)?;
        let t0_s = crate::hardware::safety::now_us() as f64 * 1e-6;
        let state = Arc::new(Mutex::new(WorldState {
            sim,
            command: VelocityCommand::default(),
            t0_s,
            truth: vec![StampedPose {
                t: t0_s,
                pose: start,
            }],
            ticks: [0.0; 2],
        }));
        let stop = Arc::new(AtomicBool::new(false));
        let (st, sp) = (state.clone(), stop.clone());
        let handle = std::thread::Builder::new()
            .name("fake-world".into())
            .spawn(move || physics(&st, &sp))
            .map_err(|e| e.to_string())?;
        Ok(Self {
            state,
            walls,
            stop,
            handle: Some(handle),
        })
    }

    /// The state, locked.
    pub fn lock(&self) -> MutexGuard<'_, WorldState> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// A handle for the devices.
    pub fn handle(&self) -> WorldHandle {
        WorldHandle {
            state: self.state.clone(),
            walls: self.walls.clone(),
        }
    }

    /// The true track so far.
    pub fn truth(&self) -> Vec<StampedPose> {
        self.lock().truth.clone()
    }
}

impl Drop for FakeWorld {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// What a fake device holds of the world.
#[derive(Clone, Debug)]
pub struct WorldHandle {
    state: Arc<Mutex<WorldState>>,
    /// The walls.
    pub walls: Arc<World>,
}

impl WorldHandle {
    /// The state, locked.
    pub fn lock(&self) -> MutexGuard<'_, WorldState> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The true pose at Unix time `t` (clamped to the track) and the latest time.
    pub fn pose_at(&self, t: f64) -> (Pose2, f64) {
        let s = self.lock();
        let last = s.truth.last().copied().unwrap_or_default();
        let pose = if t >= last.t {
            last.pose
        } else {
            interpolate_track(&s.truth, t).unwrap_or(last.pose)
        };
        (pose, last.t)
    }
}

fn physics(state: &Mutex<WorldState>, stop: &AtomicBool) {
    let mut last = Instant::now();
    while !stop.load(Ordering::Acquire) {
        std::thread::sleep(Duration::from_millis(5));
        let now = Instant::now();
        let dt = (now - last).as_secs_f64();
        last = now;
        let mut s = state.lock().unwrap_or_else(|e| e.into_inner());
        let cmd = s.command;
        let before = s.sim.collision_count();
        let out = s.sim.step(cmd, dt);
        let t0 = s.t0_s;
        s.truth.extend(out.true_poses.iter().map(|p| StampedPose {
            t: t0 + p.t,
            pose: p.pose,
        }));
        if out.collision_count == before {
            let robot = *s.sim.robot_config();
            let w = robot.wheel_speeds(&cmd);
            let k = dt * COUNTS_PER_REV / std::f64::consts::TAU;
            s.ticks[0] += w.left_radps * k;
            s.ticks[1] -= w.right_radps * k;
        }
    }
}

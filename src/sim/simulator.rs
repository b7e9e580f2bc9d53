//! The simulator without any ECS: a true world, the robot's true pose, its wheel
//! odometry and its lidar, advanced together by [`Simulator::step`].
//!
//! A step of `dt` holds the velocity command (as the firmware holds the last command) and
//! is cut into `n = ceil(dt / SUBSTEP_S)` equal sub-steps of `h = dt / n`. In each one
//! the wheels turn at constant speed, so the true pose moves along one exact arc
//! ([`wheel_travel_delta`]); if the arc's end would touch a wall the robot does not move
//! and its wheels stall (the odometry does not advance either), and the first blocked
//! sub-step of a contact counts one collision. The lidar measures each beam whose time
//! falls in the sub-step at the true pose of that instant, on the same arc.
//!
//! Time is the sum of the stepped `dt`s, starting at 0: never the wall clock. Randomness
//! comes from two streams of one seed (odometry, and the lidar one `jump()` ahead), so
//! the odometry noise does not depend on the lidar settings and the output is a function
//! of the seed and the commands only.
//!
//! Faults ([`FaultsConfig`], none by default) act at the first sub-step ending at or
//! after their time: kidnaps move the true pose, wheel slips the odometry, obstacles
//! switch on and off in the true world; dropped and corrupted turns are measured as
//! usual and then withheld or altered, with the corruption drawn from a third stream
//! (the lidar's `jump()`ed again), so faults leave the other noise unchanged.

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

use super::diff_drive::{RobotConfig, WheelTravel, wheel_travel_delta};
use super::faults::{FaultPlayer, FaultStats, FaultsConfig};
use super::lidar_sim::{LidarConfig, LidarSim};
use super::wheel_odometry::{OdometryNoiseConfig, WheelOdometry};
use super::world::World;
use crate::geometry::{Pose2, StampedPose};
use crate::sensor::{Odometry, Scan, VelocityCommand};

/// Longest internal sub-step, seconds: odometry and true poses are produced at its end
/// (100 Hz, inside the firmware's 25-220 Hz), and at 0.5 m/s the robot moves 5 mm in
/// it, so a blocked robot stops within 5 mm of the wall.
pub const SUBSTEP_S: f64 = 0.01;

/// What one [`Simulator::step`] produced.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SimOutput {
    /// The odometry pose at the end of every sub-step, in time order; the last one is at
    /// the end of the step.
    pub odometry: Vec<Odometry>,
    /// The true pose at the end of every sub-step (same times as `odometry`).
    pub true_poses: Vec<StampedPose>,
    /// The turns whose last beam was measured during the step, oldest first; a turn
    /// starting at `t` completes at `t + scan_period_s`.
    pub scans: Vec<Scan>,
    /// Collision episodes since the simulator started.
    pub collision_count: u64,
}

/// The simulated robot in its world.
#[derive(Clone, Debug)]
pub struct Simulator {
    world: World,
    robot: RobotConfig,
    odometry: WheelOdometry,
    lidar: LidarSim,
    pose: Pose2,
    time_s: f64,
    odometry_rng: Xoshiro256PlusPlus,
    lidar_rng: Xoshiro256PlusPlus,
    collision_count: u64,
    /// True while the last sub-step was blocked: a contact already counted. The episode
    /// ends at the first sub-step that is not blocked (moving freely or standing still).
    in_contact: bool,
    faults: FaultPlayer,
    fault_rng: Xoshiro256PlusPlus,
}

impl Simulator {
    /// A simulator at time 0 with the robot at `start` and its odometry reading `start`
    /// too (so perfect odometry equals the true pose); the lidar's first turn starts at 0.
    ///
    /// # Errors
    /// A config's `validate` message, or a start pose whose disc touches a wall.
    pub fn new(
        world: World,
        start: Pose2,
        robot: RobotConfig,
        odometry_noise: OdometryNoiseConfig,
        lidar: LidarConfig,
        seed: u64,
    ) -> Result<Self, String> {
        robot.validate()?;
        odometry_noise.validate()?;
        lidar.validate()?;
        if world.collides(start.x, start.y, robot.robot_radius_m) {
            return Err(format!(
                "start pose ({}, {}) touches a wall",
                start.x, start.y
            ));
        }
        let odometry_rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut lidar_rng = odometry_rng.clone();
        lidar_rng.jump();
        let mut fault_rng = lidar_rng.clone();
        fault_rng.jump();
        Ok(Self {
            world,
            robot,
            odometry: WheelOdometry::new(odometry_noise, robot.base_radius_m, start),
            lidar: LidarSim::new(lidar, 0.0),
            pose: start,
            time_s: 0.0,
            odometry_rng,
            lidar_rng,
            collision_count: 0,
            in_contact: false,
            faults: FaultPlayer::default(),
            fault_rng,
        })
    }

    /// The same simulator with `faults` (checked by [`FaultsConfig::validate`]).
    ///
    /// # Errors
    /// The validation message.
    pub fn with_faults(mut self, faults: FaultsConfig) -> Result<Self, String> {
        self.faults = FaultPlayer::new(faults, &self.world)?;
        if let Some(w) = self.faults.world_at(self.time_s) {
            self.world = w;
        }
        Ok(self)
    }

    /// What the faults did so far.
    pub fn fault_stats(&self) -> &FaultStats {
        &self.faults.stats
    }

    /// Applies the faults due by `t`: the world's obstacles, kidnaps, odometry spikes.
    fn apply_faults(&mut self, t: f64) {
        if let Some(w) = self.faults.world_at(t) {
            self.world = w;
        }
        let radius = self.robot.robot_radius_m;
        if let Some(to) = self.faults.due_kidnap(t, self.pose, &self.world, radius) {
            self.pose = to;
            self.in_contact = false;
        }
        for delta in self.faults.due_slips(t) {
            self.odometry.slip(&delta);
        }
    }

    /// Advances by `dt_s` seconds under `cmd` (clamped by [`RobotConfig::wheel_speeds`]).
    /// A `dt_s` that is not a positive finite number advances nothing and returns no
    /// samples.
    pub fn step(&mut self, cmd: VelocityCommand, dt_s: f64) -> SimOutput {
        let mut out = SimOutput {
            collision_count: self.collision_count,
            ..Default::default()
        };
        if !(dt_s > 0.0 && dt_s.is_finite()) {
            return out;
        }
        let n = ((dt_s / SUBSTEP_S) - 1e-9).ceil().max(1.0) as usize;
        let h = dt_s / n as f64;
        let t0 = self.time_s;
        let speeds = self.robot.wheel_speeds(&cmd);
        let travel = self.robot.travel(&speeds, h);
        let base = self.robot.base_radius_m;
        let delta = wheel_travel_delta(&travel, base);
        out.odometry.reserve(n);
        out.true_poses.reserve(n);
        for k in 0..n {
            let t_start = t0 + k as f64 * h;
            let t_end = if k + 1 == n {
                t0 + dt_s
            } else {
                t0 + (k + 1) as f64 * h
            };
            if self.faults.is_active() {
                self.apply_faults(t_end);
            }
            let start = self.pose;
            let end = start.compose(&delta);
            let blocked = self.world.collides(end.x, end.y, self.robot.robot_radius_m);
            if blocked && !self.in_contact {
                self.collision_count += 1;
            }
            self.in_contact = blocked;
            // The pose at time t inside the sub-step: the same arc, a fraction of the way.
            let pose_at = |t: f64| {
                if blocked {
                    return start;
                }
                let f = (t - t_start) / h;
                let part = WheelTravel {
                    left_m: travel.left_m * f,
                    right_m: travel.right_m * f,
                };
                start.compose(&wheel_travel_delta(&part, base))
            };
            self.lidar.advance(
                &self.world,
                t_end,
                pose_at,
                &mut self.lidar_rng,
                &mut out.scans,
            );
            let rolled = if blocked {
                WheelTravel::default()
            } else {
                travel
            };
            if !blocked {
                self.pose = end;
            }
            let odo = self.odometry.update(&rolled, &mut self.odometry_rng);
            out.odometry.push(Odometry {
                time_s: t_end,
                pose: odo,
            });
            out.true_poses.push(StampedPose {
                t: t_end,
                pose: self.pose,
            });
        }
        self.time_s = t0 + dt_s;
        out.collision_count = self.collision_count;
        if self.faults.is_active() {
            self.faults
                .filter_scans(&mut out.scans, &mut self.fault_rng);
        }
        out
    }

    /// Seconds simulated so far.
    #[inline]
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// The true pose now.
    #[inline]
    pub fn true_pose(&self) -> Pose2 {
        self.pose
    }

    /// The odometry reading now.
    #[inline]
    pub fn odometry(&self) -> Odometry {
        Odometry {
            time_s: self.time_s,
            pose: self.odometry.pose(),
        }
    }

    /// Collision episodes so far.
    #[inline]
    pub fn collision_count(&self) -> u64 {
        self.collision_count
    }

    /// The true world.
    #[inline]
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The robot's configuration.
    #[inline]
    pub fn robot_config(&self) -> &RobotConfig {
        &self.robot
    }

    /// The lidar's configuration.
    #[inline]
    pub fn lidar_config(&self) -> &LidarConfig {
        self.lidar.config()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::room;
    use crate::geometry::interpolate_track;

    /// A 4 m × 2 m room (interior x 0.05..4.05, y 0.05..2.05) with the default robot.
    fn sim_with(
        noise: OdometryNoiseConfig,
        lidar: LidarConfig,
        start: Pose2,
    ) -> Result<Simulator, String> {
        Simulator::new(room(80, 40), start, RobotConfig::default(), noise, lidar, 0)
    }

    fn sim(noise: OdometryNoiseConfig, start: Pose2) -> Simulator {
        sim_with(noise, LidarConfig::default(), start).unwrap()
    }

    fn cmd(v: f64, w: f64) -> VelocityCommand {
        VelocityCommand {
            linear_mps: v,
            angular_radps: w,
        }
    }

    #[test]
    fn step_emits_substep_samples_and_scans_on_time() {
        let mut s = sim(OdometryNoiseConfig::none(), Pose2::new(1.0, 1.0, 0.0));
        // 0.1 s → ten 10 ms sub-steps; the first turn (started at 0) completes at 0.1.
        let out = s.step(cmd(0.2, 0.0), 0.1);
        assert_eq!(out.odometry.len(), 10);
        assert!((out.odometry[0].time_s - 0.01).abs() < 1e-15);
        assert_eq!(out.odometry[9].time_s, 0.1);
        assert_eq!(out.scans.len(), 1);
        assert_eq!((out.scans[0].time_s, out.scans[0].beams.len()), (0.0, 300));
        assert!((s.true_pose().x - 1.02).abs() < 1e-12);
        // 0.025 s → three sub-steps of 8.33 ms and no turn completes; then 0.175 s (18
        // sub-steps) completes the turns of 0.1 and 0.2 (whose last beam is at 0.29967).
        let out = s.step(cmd(0.2, 0.0), 0.025);
        assert_eq!((out.odometry.len(), out.scans.len()), (3, 0));
        let out = s.step(cmd(0.2, 0.0), 0.175);
        assert_eq!(out.odometry.len(), 18);
        assert_eq!(
            out.scans.iter().map(|x| x.time_s).collect::<Vec<_>>(),
            [0.1, 0.2]
        );
        assert!((s.time_s() - 0.3).abs() < 1e-15);
        assert!(s.step(cmd(1.0, 0.0), 0.0).odometry.is_empty());
    }

    #[test]
    fn zero_noise_odometry_equals_truth() {
        let mut s = sim(OdometryNoiseConfig::none(), Pose2::new(1.0, 1.0, 0.3));
        for k in 0..50 {
            let out = s.step(cmd(0.3, if k < 25 { 1.2 } else { -0.7 }), 0.1);
            for (o, t) in out.odometry.iter().zip(&out.true_poses) {
                assert_eq!(o.pose, t.pose);
            }
        }
    }

    #[test]
    fn a_wall_stops_the_robot_and_counts_one_collision() {
        // Facing the right wall (x = 4.05) from x = 3.0 at 0.5 m/s: the disc (0.1 m) stops
        // within one sub-step (5 mm) of x = 3.95 and stays; 3 s of pushing is one episode.
        let mut s = sim(OdometryNoiseConfig::none(), Pose2::new(3.0, 1.0, 0.0));
        let mut out = SimOutput::default();
        for _ in 0..30 {
            out = s.step(cmd(0.5, 0.0), 0.1);
        }
        let x = s.true_pose().x;
        assert!(x < 3.95 && x > 3.945, "{x}");
        assert_eq!(out.collision_count, 1);
        // The wheels stall: the odometry stopped where the robot did.
        assert_eq!(s.odometry().pose, s.true_pose());
        // Backing off, then driving in again is a second episode.
        s.step(cmd(-0.2, 0.0), 0.5);
        for _ in 0..10 {
            s.step(cmd(0.5, 0.0), 0.1);
        }
        assert_eq!(s.collision_count(), 2);
        // Turning in place against the wall is free: a disc turns within itself.
        assert_eq!(s.step(cmd(0.0, 2.0), 0.5).collision_count, 2);
        assert!((s.true_pose().theta - 1.0).abs() < 1e-9);
        let inside_wall = Pose2::new(0.1, 1.0, 0.0);
        assert!(
            sim_with(
                OdometryNoiseConfig::none(),
                LidarConfig::default(),
                inside_wall
            )
            .is_err()
        );
    }

    #[test]
    fn scans_are_taken_along_the_true_motion() {
        // Driving +x at 0.4 m/s, facing +x: beam 0 (forward) of the turn starting at 0.3
        // is taken at 0.3 s, when the right wall is 4.05 − (1.0 + 0.12) m away. Beam 150
        // (backwards) at 0.35 s sees the left wall 1.14 − 0.05 m away.
        let exact = LidarConfig {
            range_noise_std_m: 0.0,
            ..Default::default()
        };
        let mut s = sim_with(
            OdometryNoiseConfig::none(),
            exact,
            Pose2::new(1.0, 1.0, 0.0),
        )
        .unwrap();
        let mut scans = Vec::new();
        let mut track = vec![StampedPose {
            t: 0.0,
            pose: s.true_pose(),
        }];
        for _ in 0..5 {
            let out = s.step(cmd(0.4, 0.0), 0.1);
            scans.extend(out.scans);
            track.extend(out.true_poses);
        }
        let turn = scans
            .iter()
            .find(|x| (x.time_s - 0.3).abs() < 1e-12)
            .unwrap();
        assert!((turn.beams[0].range_m as f64 - 2.93).abs() < 1e-5);
        assert!((turn.beams[150].range_m as f64 - 1.09).abs() < 1e-5);
        // The track agrees with the beam times: at 0.35 s the robot is at x = 1.14.
        assert!((interpolate_track(&track, 0.35).unwrap().x - 1.14).abs() < 1e-12);
    }

    #[test]
    fn same_seed_same_output_and_seeds_differ() {
        let run = |seed: u64| {
            let world = room(80, 40);
            let (robot, noise, lidar) = (
                RobotConfig::default(),
                OdometryNoiseConfig::default(),
                LidarConfig::default(),
            );
            let mut s = Simulator::new(world, Pose2::new(1.0, 1.0, 0.0), robot, noise, lidar, seed)
                .unwrap();
            (0..40)
                .map(|k| s.step(cmd(0.25, if k % 10 < 5 { 0.0 } else { 1.0 }), 0.1))
                .collect::<Vec<_>>()
        };
        let a = run(11);
        assert_eq!(a, run(11));
        assert_ne!(a, run(12));
        assert_eq!(a.iter().map(|o| o.scans.len()).sum::<usize>(), 40);
    }
}

//! A simulated RPLidar A1: one exact ray cast per beam, taken while the robot moves.
//!
//! The real A1 spins clockwise seen from above, and so does this one: beam `i` of `n` in
//! a turn that starts at `t0` is taken at `t0 + i·T/n` (`T` the scan period) in lidar
//! direction `−2π·i/n` (counter-clockwise, so 0, then just right of forward, ...). In
//! the [`Scan`] it becomes a [`Beam`] with the robot-frame CCW angle
//! `wrap(mount_theta − 2π·i/n)` and `dt_s = i·T/n`, in the order measured, as the log
//! replay delivers real scans. The ray starts at the lidar's true pose at that instant,
//! `pose(t) ⊕ mount`, so a scan taken during a turn is skewed like a real one.
//!
//! Range: the distance `d` to the first wall along the ray; a ray that meets no wall
//! within `max_range_m`, or meets one nearer than `min_range_m`, reads `0.0`, as the A1
//! reports "no return" (consumers drop ranges `<= min_range`); otherwise the reading is
//! `d + σ·n`, `n ~ N(0, 1)`.
//!
//! Ranges are measured from the lidar centre, which sits at `(mount_x_m, mount_y_m)` in
//! the robot frame; with the default zero mount it is the robot's origin.

use std::f64::consts::TAU;

use rand::{Rng, RngExt};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use super::world::World;
use crate::geometry::{Pose2, wrap_angle};
use crate::sensor::{Beam, Scan};

/// The most beams a simulated turn may have (the A1 gives about 300, the densest
/// RPLidar a few thousand).
pub const MAX_BEAMS_PER_TURN: usize = 100_000;

/// The simulated lidar.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LidarConfig {
    /// Beams per turn, at most [`MAX_BEAMS_PER_TURN`]. Default 300 (the A1's 2 kS/s at 7-10 Hz gives 200-290; the course
    /// log has 290-297).
    pub beams_per_turn: usize,
    /// Shorter true ranges read 0 (no return). Default 0.15 m (A1 datasheet).
    pub min_range_m: f64,
    /// Rays that meet nothing within it read 0 (no return). Default 12.0 m (A1M8).
    pub max_range_m: f64,
    /// Standard deviation of the Gaussian range noise, metres. Default 0.01.
    pub range_noise_std_m: f64,
    /// Time of one turn, seconds, in 0.1..=0.2 (5-10 Hz). Default 0.1 (10 Hz, the MBot
    /// with the lidar power update).
    pub scan_period_s: f64,
    /// Lidar centre ahead of the robot origin, metres. Default 0.
    pub mount_x_m: f64,
    /// Lidar centre left of the robot origin, metres. Default 0.
    pub mount_y_m: f64,
    /// Lidar zero direction, CCW from the robot's x axis, radians. Default 0.
    pub mount_theta_rad: f64,
}

impl Default for LidarConfig {
    fn default() -> Self {
        Self {
            beams_per_turn: 300,
            min_range_m: 0.15,
            max_range_m: 12.0,
            range_noise_std_m: 0.01,
            scan_period_s: 0.1,
            mount_x_m: 0.0,
            mount_y_m: 0.0,
            mount_theta_rad: 0.0,
        }
    }
}

impl LidarConfig {
    /// Checks the values; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        // Each turn allocates its beams: a huge count must be an error, not an abort.
        if !(1..=MAX_BEAMS_PER_TURN).contains(&self.beams_per_turn) {
            return Err(format!(
                "beams_per_turn must be 1 to {MAX_BEAMS_PER_TURN} (got {})",
                self.beams_per_turn
            ));
        }
        if !(self.min_range_m >= 0.0
            && self.max_range_m > self.min_range_m
            && self.max_range_m.is_finite())
        {
            return Err("max_range_m must be finite and exceed min_range_m >= 0".into());
        }
        if !(self.range_noise_std_m >= 0.0 && self.range_noise_std_m.is_finite()) {
            return Err("range_noise_std_m must be a finite number >= 0".into());
        }
        if !(0.1..=0.2).contains(&self.scan_period_s) {
            return Err(format!(
                "scan_period_s must lie in 0.1..=0.2, got {}",
                self.scan_period_s
            ));
        }
        if ![self.mount_x_m, self.mount_y_m, self.mount_theta_rad]
            .iter()
            .all(|v| v.is_finite())
        {
            return Err("mount_x_m, mount_y_m and mount_theta_rad must be finite".into());
        }
        Ok(())
    }

    /// The lidar's pose in the robot frame.
    #[inline]
    pub fn mount(&self) -> Pose2 {
        Pose2::new(self.mount_x_m, self.mount_y_m, self.mount_theta_rad)
    }

    /// Time of beam `i` after the start of its turn, seconds.
    #[inline]
    pub fn beam_dt_s(&self, i: usize) -> f64 {
        i as f64 * self.scan_period_s / self.beams_per_turn as f64
    }

    /// Direction of beam `i` in the lidar frame, CCW radians (it turns clockwise).
    #[inline]
    fn lidar_angle_rad(&self, i: usize) -> f64 {
        -TAU * i as f64 / self.beams_per_turn as f64
    }

    /// Direction of beam `i` in the robot frame, CCW radians, wrapped.
    #[inline]
    pub fn beam_angle_rad(&self, i: usize) -> f64 {
        wrap_angle(self.mount_theta_rad + self.lidar_angle_rad(i))
    }
}

/// Measures beam `i` of a turn with the robot at `robot` (its true pose at the beam's
/// time). Always draws one normal, so the RNG stream does not depend on the ranges.
pub fn measure_beam(
    world: &World,
    cfg: &LidarConfig,
    i: usize,
    robot: &Pose2,
    rng: &mut impl Rng,
) -> Beam {
    let sensor = robot.compose(&cfg.mount());
    let d = world.ray(
        sensor.x,
        sensor.y,
        sensor.theta + cfg.lidar_angle_rad(i),
        cfg.max_range_m,
    );
    let noise: f64 = rng.sample(StandardNormal);
    let valid = d >= cfg.min_range_m && d < cfg.max_range_m;
    let range = if valid {
        (d + cfg.range_noise_std_m * noise).max(0.0)
    } else {
        0.0
    };
    Beam {
        range_m: range as f32,
        angle_rad: cfg.beam_angle_rad(i) as f32,
        dt_s: cfg.beam_dt_s(i) as f32,
    }
}

/// A lidar spinning without pause: turn `k` starts at `start_time_s + k·scan_period_s`.
#[derive(Clone, Debug, PartialEq)]
pub struct LidarSim {
    cfg: LidarConfig,
    start_time_s: f64,
    /// Index of the turn in progress (turns are timed from the start, so no drift).
    turn: u64,
    /// The turn in progress: its `time_s` and the beams measured so far.
    scan: Scan,
}

impl LidarSim {
    /// A lidar whose first turn starts at `start_time_s`.
    pub fn new(cfg: LidarConfig, start_time_s: f64) -> Self {
        let scan = Scan {
            time_s: start_time_s,
            beams: Vec::with_capacity(cfg.beams_per_turn),
        };
        Self {
            cfg,
            start_time_s,
            turn: 0,
            scan,
        }
    }

    /// The configuration.
    #[inline]
    pub fn config(&self) -> &LidarConfig {
        &self.cfg
    }

    /// Measures every beam whose time is before `until_s`, with `pose_at(t)` the robot's
    /// true pose at beam time `t`, and appends each turn that completes (its last beam
    /// measured) to `completed`. `pose_at` is called with increasing times, all at or
    /// after the previous call's `until_s`.
    pub fn advance(
        &mut self,
        world: &World,
        until_s: f64,
        mut pose_at: impl FnMut(f64) -> Pose2,
        rng: &mut impl Rng,
        completed: &mut Vec<Scan>,
    ) {
        let n = self.cfg.beams_per_turn;
        loop {
            let i = self.scan.beams.len();
            let t = self.scan.time_s + self.cfg.beam_dt_s(i);
            if t >= until_s {
                return;
            }
            let beam = measure_beam(world, &self.cfg, i, &pose_at(t), rng);
            self.scan.beams.push(beam);
            if i + 1 == n {
                self.turn += 1;
                let next = self.start_time_s + self.turn as f64 * self.cfg.scan_period_s;
                let fresh = Scan {
                    time_s: next,
                    beams: Vec::with_capacity(n),
                };
                completed.push(std::mem::replace(&mut self.scan, fresh));
            }
        }
    }
}

/// One whole turn starting at `time_s`, the robot at `pose_at(t)` for each beam time `t`.
pub fn simulate_scan(
    world: &World,
    cfg: &LidarConfig,
    time_s: f64,
    pose_at: impl FnMut(f64) -> Pose2,
    rng: &mut impl Rng,
) -> Scan {
    let mut done = Vec::with_capacity(1);
    LidarSim::new(*cfg, time_s).advance(world, time_s + cfg.scan_period_s, pose_at, rng, &mut done);
    done.pop()
        .expect("a whole period measures every beam of the turn")
}

#[cfg(test)]
mod tests {
    use std::f64::consts::{FRAC_PI_2, PI};

    use super::*;
    use crate::fixtures::{mean_std, room, seeded};

    /// The interior spans x 0.05..2.05 and y 0.05..1.05.
    fn room_2x1() -> World {
        room(40, 20)
    }

    fn exact() -> LidarConfig {
        LidarConfig {
            range_noise_std_m: 0.0,
            ..Default::default()
        }
    }

    fn range(b: &Beam) -> f64 {
        b.range_m as f64
    }

    #[test]
    fn beams_sweep_clockwise_in_the_robot_frame() {
        let c = LidarConfig::default();
        assert_eq!(c.beam_angle_rad(0), 0.0);
        // Beam 75 of 300 is a quarter turn clockwise: the robot's right.
        assert!((c.beam_angle_rad(75) + FRAC_PI_2).abs() < 1e-12);
        assert!((c.beam_angle_rad(150) - PI).abs() < 1e-12);
        assert!((c.beam_angle_rad(225) - FRAC_PI_2).abs() < 1e-12);
        assert!((c.beam_dt_s(150) - 0.05).abs() < 1e-15);
    }

    #[test]
    fn square_room_ranges_at_robot_frame_angles() {
        // Robot at (0.55, 0.30) facing +y: forward (beam 0) hits the top wall 0.75 m
        // away, its left (+90° CCW, beam 225) the left wall 0.5 m away, its right
        // (beam 75) the right wall 1.5 m away, behind (beam 150) the floor 0.25 m away.
        let world = room_2x1();
        let pose = Pose2::new(0.55, 0.3, FRAC_PI_2);
        let scan = simulate_scan(&world, &exact(), 2.0, |_| pose, &mut seeded(0));
        assert_eq!((scan.time_s, scan.beams.len()), (2.0, 300));
        for (i, want) in [(0, 0.75), (75, 1.5), (150, 0.25), (225, 0.5)] {
            let b = &scan.beams[i];
            assert!((range(b) - want).abs() < 1e-6, "beam {i}: {}", b.range_m);
            assert!((b.angle_rad as f64 - exact().beam_angle_rad(i)).abs() < 1e-7);
        }
        // Every beam ends on the room's boundary.
        for b in &scan.beams {
            let a = FRAC_PI_2 + b.angle_rad as f64;
            let (x, y) = (0.55 + range(b) * a.cos(), 0.3 + range(b) * a.sin());
            let on_x = (x - 0.05).abs() < 1e-5 || (x - 2.05).abs() < 1e-5;
            let on_y = (y - 0.05).abs() < 1e-5 || (y - 1.05).abs() < 1e-5;
            assert!(on_x || on_y, "({x}, {y})");
        }
    }

    #[test]
    fn noise_has_the_configured_spread() {
        // 3000 beams from the middle of the room, all between 0.5 and 1.1 m away.
        let world = room_2x1();
        let mut rng = seeded(7);
        let pose = Pose2::new(1.05, 0.55, 0.3);
        let truth = simulate_scan(&world, &exact(), 0.0, |_| pose, &mut rng);
        let mut errs = Vec::new();
        for k in 0..10 {
            let s = simulate_scan(
                &world,
                &LidarConfig::default(),
                k as f64 * 0.1,
                |_| pose,
                &mut rng,
            );
            errs.extend(
                s.beams
                    .iter()
                    .zip(&truth.beams)
                    .map(|(a, b)| range(a) - range(b)),
            );
        }
        let (mean, std) = mean_std(&errs);
        assert!(
            mean.abs() < 3.0 * 0.01 / (errs.len() as f64).sqrt(),
            "{mean}"
        );
        assert!((std / 0.01 - 1.0).abs() < 0.05, "{std}");
    }

    #[test]
    fn no_return_and_too_close_read_zero() {
        let world = room_2x1();
        let mut rng = seeded(0);
        let short = LidarConfig {
            max_range_m: 0.6,
            ..exact()
        };
        let s = simulate_scan(
            &world,
            &short,
            0.0,
            |_| Pose2::new(0.55, 0.3, FRAC_PI_2),
            &mut rng,
        );
        assert_eq!(s.beams[0].range_m, 0.0); // the top wall is 0.75 m away
        assert!((range(&s.beams[225]) - 0.5).abs() < 1e-6);
        // 0.1 m from the left wall: below the 0.15 m minimum.
        let s = simulate_scan(
            &world,
            &exact(),
            0.0,
            |_| Pose2::new(0.15, 0.3, FRAC_PI_2),
            &mut rng,
        );
        assert_eq!(s.beams[225].range_m, 0.0);
    }

    #[test]
    fn each_beam_sees_the_pose_at_its_own_time() {
        // The robot faces +x and drives +y at 1 m/s from y = 0.30: beam 225 (its left)
        // is taken 0.075 s into the turn, when the top wall is 0.75 − 0.075 m away, and
        // beam 75 (its right) at 0.025 s, when the floor is 0.25 + 0.025 m away.
        let world = room_2x1();
        let pose_at = |t: f64| Pose2::new(0.55, 0.3 + (t - 1.0), 0.0);
        let s = simulate_scan(&world, &exact(), 1.0, pose_at, &mut seeded(0));
        assert!((range(&s.beams[225]) - 0.675).abs() < 1e-6);
        assert!((s.beams[225].dt_s as f64 - 0.075).abs() < 1e-7);
        assert!((range(&s.beams[75]) - 0.275).abs() < 1e-6);
    }

    #[test]
    fn turns_split_across_advances_and_mount_offsets_apply() {
        // Advancing in 7 ms pieces gives the same turns as one go.
        let world = room_2x1();
        let cfg = LidarConfig {
            mount_x_m: 0.1,
            mount_theta_rad: PI,
            ..Default::default()
        };
        let pose_at = |t: f64| Pose2::new(0.55 + 0.2 * t, 0.3, 0.1 * t);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        LidarSim::new(cfg, 0.0).advance(&world, 0.25, pose_at, &mut seeded(5), &mut a);
        let (mut sim, mut rng) = (LidarSim::new(cfg, 0.0), seeded(5));
        for k in 1..=36 {
            sim.advance(
                &world,
                (k as f64 * 0.007).min(0.25),
                pose_at,
                &mut rng,
                &mut b,
            );
        }
        assert_eq!(a.len(), 2);
        assert_eq!(a, b);
        assert_eq!(a[1].time_s, 0.1);
        // Mount yaw π: beam 0 looks backwards, from 0.1 m ahead of the robot origin.
        let cfg = LidarConfig {
            range_noise_std_m: 0.0,
            ..cfg
        };
        let s = simulate_scan(&world, &cfg, 0.0, |_| Pose2::new(0.55, 0.3, 0.0), &mut rng);
        assert!((s.beams[0].angle_rad as f64 - PI).abs() < 1e-6);
        assert!((range(&s.beams[0]) - 0.6).abs() < 1e-6);
    }
}

//! Faults the simulator can inject, as typed scenario fields (`faults:`): what real
//! robots meet and a frozen map does not know about.
//!
//! - **Lidar dropout** (`lidar_dropouts`): turns that start inside a window are measured
//!   (the random streams advance as usual) but not delivered, as when the lidar's USB
//!   link stalls.
//! - **Spurious short ranges** (`spurious_ranges`): inside a window each beam, with
//!   probability `fraction`, reads a range drawn uniformly in `[min_range_m,
//!   max_range_m]` instead of the true one (a person walking by, a cable in front of the
//!   lidar).
//! - **Obstacles after mapping** (`obstacles`): an axis-aligned box of wall cells that
//!   exists in the simulated world from `appear_s` (and until `vanish_s`, if given); a
//!   moved obstacle is one that vanishes and another that appears. Only the simulated
//!   world changes, never the map the stack was given.
//! - **Wheel slip** (`wheel_slips`): at `at_s` the odometry registers a motion the robot
//!   did not make, `(forward_m, 0, turn_rad)` composed onto the odometry pose (a wheel
//!   spinning on a slippery patch): a spike in the odometry.
//! - **Kidnapping** (`kidnaps`): at `at_s` the true robot is carried by `(dx_m, dy_m)`
//!   in the world frame and turned by `dtheta_rad`, with nothing in the odometry or
//!   the lidar stream telling the stack. A destination whose disc touches a wall, or
//!   off the world's grid, is refused (the robot stays) and counted as skipped.
//!
//! Times are simulated seconds. The spurious ranges use their own random stream, so a
//! scenario with faults has the same odometry and lidar noise as without.

use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use super::world::World;
use crate::geometry::{Pose2, wrap_angle};
use crate::mapping::Cell;
use crate::mapping::log_odds::LOG_ODDS_MAX;
use crate::sensor::Scan;

/// A time window `[from_s, to_s)`, simulated seconds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeWindow {
    /// Start, s (included).
    pub from_s: f64,
    /// End, s (excluded).
    pub to_s: f64,
}

impl TimeWindow {
    /// True when `t` lies in the window.
    #[inline]
    pub fn contains(&self, t: f64) -> bool {
        t >= self.from_s && t < self.to_s
    }

    fn validate(&self) -> Result<(), String> {
        if !(self.from_s >= 0.0 && self.to_s > self.from_s && self.to_s.is_finite()) {
            return Err(format!(
                "needs 0 <= from_s < to_s, finite (got {} .. {})",
                self.from_s, self.to_s
            ));
        }
        Ok(())
    }
}

/// Spurious short ranges in a window.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpuriousRanges {
    /// When.
    pub window: TimeWindow,
    /// Share of beams replaced, in [0, 1].
    pub fraction: f64,
    /// Shortest spurious range, m. Default 0.2 (just beyond the A1's 0.15 m minimum).
    #[serde(default = "default_spurious_min")]
    pub min_range_m: f64,
    /// Longest spurious range, m. Default 1.0.
    #[serde(default = "default_spurious_max")]
    pub max_range_m: f64,
}

fn default_spurious_min() -> f64 {
    0.2
}

fn default_spurious_max() -> f64 {
    1.0
}

/// A box of wall cells added to the simulated world.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AddedObstacle {
    /// Left edge, m (world frame).
    pub min_x_m: f64,
    /// Bottom edge, m.
    pub min_y_m: f64,
    /// Right edge, m.
    pub max_x_m: f64,
    /// Top edge, m.
    pub max_y_m: f64,
    /// When it appears, s. Default 0 (there from the start, absent from the map).
    #[serde(default)]
    pub appear_s: f64,
    /// When it goes away again, s. Default never.
    #[serde(default)]
    pub vanish_s: Option<f64>,
}

/// An odometry spike.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WheelSlip {
    /// When, s.
    pub at_s: f64,
    /// Travel the odometry reports that did not happen, m (robot frame, forward).
    pub forward_m: f64,
    /// Turn the odometry reports that did not happen, rad (CCW).
    #[serde(default)]
    pub turn_rad: f64,
}

/// A kidnapping: the true robot is moved.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Kidnap {
    /// When, s.
    pub at_s: f64,
    /// Displacement along world x, m.
    pub dx_m: f64,
    /// Displacement along world y, m.
    pub dy_m: f64,
    /// Turn, rad (CCW).
    pub dtheta_rad: f64,
}

/// Every fault of a scenario. Default: none.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FaultsConfig {
    /// Windows in which no scan is delivered.
    pub lidar_dropouts: Vec<TimeWindow>,
    /// Windows with spurious short ranges.
    pub spurious_ranges: Vec<SpuriousRanges>,
    /// Obstacles in the simulated world that the map does not have.
    pub obstacles: Vec<AddedObstacle>,
    /// Odometry spikes.
    pub wheel_slips: Vec<WheelSlip>,
    /// Teleports of the true robot.
    pub kidnaps: Vec<Kidnap>,
}

fn finite(name: &str, vals: &[f64]) -> Result<(), String> {
    if vals.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(format!("{name} must be finite"))
    }
}

impl FaultsConfig {
    /// True when there is no fault.
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }

    /// Checks every value; the error names the list, the entry (from 0) and the field.
    pub fn validate(&self) -> Result<(), String> {
        for (i, w) in self.lidar_dropouts.iter().enumerate() {
            w.validate()
                .map_err(|e| format!("lidar_dropouts[{i}]: {e}"))?;
        }
        for (i, s) in self.spurious_ranges.iter().enumerate() {
            let at = |e: String| format!("spurious_ranges[{i}].{e}");
            s.window
                .validate()
                .map_err(|e| at(format!("window: {e}")))?;
            if !(0.0..=1.0).contains(&s.fraction) {
                return Err(at(format!(
                    "fraction must be in [0, 1] (got {})",
                    s.fraction
                )));
            }
            if !(s.min_range_m > 0.0 && s.max_range_m >= s.min_range_m && s.max_range_m.is_finite())
            {
                return Err(at(
                    "min_range_m, max_range_m: need 0 < min <= max, finite".into()
                ));
            }
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            let at = |e: String| format!("obstacles[{i}].{e}");
            finite(
                "min_x_m, min_y_m, max_x_m, max_y_m",
                &[o.min_x_m, o.min_y_m, o.max_x_m, o.max_y_m],
            )
            .map_err(at)?;
            if !(o.max_x_m > o.min_x_m && o.max_y_m > o.min_y_m) {
                return Err(at("max_x_m, max_y_m must exceed min_x_m, min_y_m".into()));
            }
            if !(o.appear_s >= 0.0 && o.appear_s.is_finite()) {
                return Err(at("appear_s must be finite and >= 0".into()));
            }
            if let Some(v) = o.vanish_s
                && !(v > o.appear_s && v.is_finite())
            {
                return Err(at(format!(
                    "vanish_s must be finite and > appear_s (got {v})"
                )));
            }
        }
        for (i, s) in self.wheel_slips.iter().enumerate() {
            finite(
                "at_s, forward_m, turn_rad",
                &[s.at_s, s.forward_m, s.turn_rad],
            )
            .map_err(|e| format!("wheel_slips[{i}].{e}"))?;
            if s.at_s < 0.0 {
                return Err(format!("wheel_slips[{i}].at_s must be >= 0"));
            }
        }
        for (i, k) in self.kidnaps.iter().enumerate() {
            finite(
                "at_s, dx_m, dy_m, dtheta_rad",
                &[k.at_s, k.dx_m, k.dy_m, k.dtheta_rad],
            )
            .map_err(|e| format!("kidnaps[{i}].{e}"))?;
            if k.at_s < 0.0 {
                return Err(format!("kidnaps[{i}].at_s must be >= 0"));
            }
        }
        Ok(())
    }

    /// True when a turn starting at `t` falls in a dropout.
    pub fn drops_scan(&self, t: f64) -> bool {
        self.lidar_dropouts.iter().any(|w| w.contains(t))
    }

    /// Replaces beams of `scan` by spurious short ranges where a window covers the
    /// beam's time; returns the number replaced. Draws two uniforms per beam in a window
    /// (none outside), so the stream depends on the windows only.
    pub fn corrupt_scan(&self, scan: &mut Scan, rng: &mut impl Rng) -> usize {
        let mut replaced = 0;
        for b in &mut scan.beams {
            let t = scan.time_s + b.dt_s as f64;
            for s in self.spurious_ranges.iter().filter(|s| s.window.contains(t)) {
                let (u, r): (f64, f64) = (rng.random(), rng.random());
                if u < s.fraction {
                    b.range_m = (s.min_range_m + r * (s.max_range_m - s.min_range_m)) as f32;
                    replaced += 1;
                }
            }
        }
        replaced
    }
}

/// What the faults did so far.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct FaultStats {
    /// Kidnaps carried out: time (s), true pose before, true pose after.
    pub kidnaps: Vec<(f64, Pose2, Pose2)>,
    /// Kidnaps refused because the destination touches a wall.
    pub kidnaps_skipped: u32,
    /// Odometry spikes applied.
    pub wheel_slips: u32,
    /// Turns withheld by dropouts.
    pub dropped_scans: u64,
    /// Beams replaced by spurious ranges.
    pub spurious_beams: u64,
    /// Times at which the true world changed (an obstacle appeared or vanished), s.
    pub world_changes_s: Vec<f64>,
}

/// Plays a [`FaultsConfig`] back as time goes on: which obstacles stand, which events
/// are due, and what happened.
#[derive(Clone, Debug, Default)]
pub struct FaultPlayer {
    config: FaultsConfig,
    /// The world without the added obstacles.
    base: Option<World>,
    obstacles_on: Vec<bool>,
    kidnaps_done: Vec<bool>,
    slips_done: Vec<bool>,
    /// What happened.
    pub stats: FaultStats,
}

impl FaultPlayer {
    /// A player of `config` over `world` (the world as mapped).
    ///
    /// # Errors
    /// The message of [`FaultsConfig::validate`].
    pub fn new(config: FaultsConfig, world: &World) -> Result<Self, String> {
        config.validate()?;
        Ok(Self {
            obstacles_on: vec![false; config.obstacles.len()],
            kidnaps_done: vec![false; config.kidnaps.len()],
            slips_done: vec![false; config.wheel_slips.len()],
            base: Some(world.clone()),
            config,
            stats: FaultStats::default(),
        })
    }

    /// True when there is a fault to play.
    pub fn is_active(&self) -> bool {
        !self.config.is_empty()
    }

    /// The true world at `t` when the set of standing obstacles changed since the last
    /// call (`None`: unchanged): the base world with every standing box painted as wall.
    pub fn world_at(&mut self, t: f64) -> Option<World> {
        let on: Vec<bool> = self
            .config
            .obstacles
            .iter()
            .map(|o| t >= o.appear_s && o.vanish_s.is_none_or(|v| t < v))
            .collect();
        if on == self.obstacles_on {
            return None;
        }
        let mut world = self.base.clone()?;
        let g = world.grid.geometry;
        for (o, _) in self.config.obstacles.iter().zip(&on).filter(|(_, on)| **on) {
            let (lo, hi) = (
                g.cell_of(o.min_x_m, o.min_y_m),
                g.cell_of(o.max_x_m, o.max_y_m),
            );
            for y in lo.y..=hi.y {
                for x in lo.x..=hi.x {
                    world.grid.set(Cell::new(x, y), LOG_ODDS_MAX);
                }
            }
        }
        self.obstacles_on = on;
        self.stats.world_changes_s.push(t);
        Some(world)
    }

    /// The true pose after the kidnaps due by `t` from `pose` (`None`: none due, or the
    /// destination of a disc of `radius_m` touches a wall of `world` or lies off its
    /// grid, which is counted as skipped).
    pub fn due_kidnap(
        &mut self,
        t: f64,
        pose: Pose2,
        world: &World,
        radius_m: f64,
    ) -> Option<Pose2> {
        let mut now = None;
        for (k, done) in self.config.kidnaps.iter().zip(&mut self.kidnaps_done) {
            if *done || t < k.at_s {
                continue;
            }
            *done = true;
            let from = now.unwrap_or(pose);
            let to = Pose2::new(
                from.x + k.dx_m,
                from.y + k.dy_m,
                wrap_angle(from.theta + k.dtheta_rad),
            );
            let g = world.geometry();
            if !g.contains(g.cell_of(to.x, to.y)) || world.collides(to.x, to.y, radius_m) {
                self.stats.kidnaps_skipped += 1;
            } else {
                self.stats.kidnaps.push((t, from, to));
                now = Some(to);
            }
        }
        now
    }

    /// The odometry spikes due by `t`, each `(forward_m, 0, turn_rad)` in the odometry's
    /// own frame.
    pub fn due_slips(&mut self, t: f64) -> Vec<Pose2> {
        let mut out = Vec::new();
        for (s, done) in self.config.wheel_slips.iter().zip(&mut self.slips_done) {
            if !*done && t >= s.at_s {
                *done = true;
                out.push(Pose2::new(s.forward_m, 0.0, s.turn_rad));
                self.stats.wheel_slips += 1;
            }
        }
        out
    }

    /// Withholds the turns that start in a dropout and corrupts the rest.
    pub fn filter_scans(&mut self, scans: &mut Vec<Scan>, rng: &mut impl Rng) {
        let before = scans.len();
        scans.retain(|s| !self.config.drops_scan(s.time_s));
        self.stats.dropped_scans += (before - scans.len()) as u64;
        for scan in scans.iter_mut() {
            self.stats.spurious_beams += self.config.corrupt_scan(scan, rng) as u64;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::seeded;
    use crate::sensor::Beam;

    fn scan(n: usize) -> Scan {
        Scan {
            time_s: 1.0,
            beams: (0..n)
                .map(|i| Beam {
                    range_m: 3.0,
                    angle_rad: i as f32 * 0.01,
                    dt_s: 0.0,
                })
                .collect(),
        }
    }

    #[test]
    fn spurious_fraction_and_range_hold_inside_the_window_only() {
        let f = FaultsConfig {
            spurious_ranges: vec![SpuriousRanges {
                window: TimeWindow {
                    from_s: 0.5,
                    to_s: 2.0,
                },
                fraction: 0.1,
                min_range_m: 0.2,
                max_range_m: 1.0,
            }],
            ..Default::default()
        };
        let mut rng = seeded(3);
        let mut s = scan(10_000);
        let n = f.corrupt_scan(&mut s, &mut rng);
        assert!((900..1100).contains(&n), "{n}");
        let short = s.beams.iter().filter(|b| b.range_m < 3.0).count();
        assert_eq!(short, n);
        assert!(
            s.beams
                .iter()
                .all(|b| b.range_m == 3.0 || (0.2..=1.0).contains(&b.range_m))
        );
        let mut late = scan(100);
        late.time_s = 2.0;
        assert_eq!(f.corrupt_scan(&mut late, &mut rng), 0);
    }

    #[test]
    fn dropout_window_is_half_open() {
        let f = FaultsConfig {
            lidar_dropouts: vec![TimeWindow {
                from_s: 1.0,
                to_s: 3.0,
            }],
            ..Default::default()
        };
        assert!(!f.drops_scan(0.9) && f.drops_scan(1.0) && f.drops_scan(2.9) && !f.drops_scan(3.0));
    }

    #[test]
    fn bad_values_name_the_entry_and_field() {
        let mut f = FaultsConfig::default();
        assert!(f.is_empty() && f.validate().is_ok());
        f.lidar_dropouts.push(TimeWindow {
            from_s: 2.0,
            to_s: 1.0,
        });
        assert!(f.validate().unwrap_err().starts_with("lidar_dropouts[0]"));
        f.lidar_dropouts.clear();
        f.kidnaps.push(Kidnap {
            at_s: 1.0,
            dx_m: f64::NAN,
            dy_m: 0.0,
            dtheta_rad: 0.0,
        });
        assert!(
            f.validate()
                .unwrap_err()
                .starts_with("kidnaps[0].at_s, dx_m")
        );
        f.kidnaps.clear();
        f.obstacles.push(AddedObstacle {
            min_x_m: 1.0,
            min_y_m: 0.0,
            max_x_m: 0.5,
            max_y_m: 1.0,
            appear_s: 0.0,
            vanish_s: None,
        });
        assert!(
            f.validate()
                .unwrap_err()
                .starts_with("obstacles[0].max_x_m")
        );
    }

    #[test]
    fn the_simulator_plays_each_fault_at_its_time() {
        use crate::fixtures::room;
        use crate::sensor::VelocityCommand;
        use crate::sim::diff_drive::RobotConfig;
        use crate::sim::lidar_sim::LidarConfig;
        use crate::sim::simulator::Simulator;
        use crate::sim::wheel_odometry::OdometryNoiseConfig;
        // A 4 m x 2 m room; the robot at (1, 1) facing +x sees the wall 3.05 m ahead.
        let faults = FaultsConfig {
            lidar_dropouts: vec![TimeWindow {
                from_s: 0.3,
                to_s: 0.5,
            }],
            obstacles: vec![AddedObstacle {
                min_x_m: 2.0,
                min_y_m: 0.8,
                max_x_m: 2.2,
                max_y_m: 1.2,
                appear_s: 0.6,
                vanish_s: Some(0.8),
            }],
            wheel_slips: vec![WheelSlip {
                at_s: 1.0,
                forward_m: 0.1,
                turn_rad: 0.0,
            }],
            kidnaps: vec![
                Kidnap {
                    at_s: 1.2,
                    dx_m: 1.0,
                    dy_m: 0.5,
                    dtheta_rad: 0.5,
                },
                Kidnap {
                    at_s: 1.4,
                    dx_m: 0.0,
                    dy_m: 5.0,
                    dtheta_rad: 0.0,
                },
            ],
            ..Default::default()
        };
        let start = Pose2::new(1.0, 1.0, 0.0);
        let exact = LidarConfig {
            range_noise_std_m: 0.0,
            ..Default::default()
        };
        let mut sim = Simulator::new(
            room(80, 40),
            start,
            RobotConfig::default(),
            OdometryNoiseConfig::none(),
            exact,
            0,
        )
        .unwrap()
        .with_faults(faults)
        .unwrap();
        let still = VelocityCommand::default();
        let mut scans = Vec::new();
        for _ in 0..16 {
            scans.extend(sim.step(still, 0.1).scans);
        }
        let times: Vec<f64> = scans
            .iter()
            .map(|s| (s.time_s * 10.0).round() / 10.0)
            .collect();
        // Turns starting at 0.3 and 0.4 are withheld.
        assert!(!times.contains(&0.3) && !times.contains(&0.4) && times.contains(&0.5));
        let ahead = |t: f64| {
            scans
                .iter()
                .find(|s| (s.time_s - t).abs() < 1e-6)
                .unwrap()
                .beams[0]
                .range_m
        };
        assert!((ahead(0.5) - 3.05).abs() < 1e-4);
        // The box stands from 0.6 to 0.8: 1 m ahead.
        assert!((ahead(0.6) - 1.0).abs() < 1e-4 && (ahead(0.9) - 3.05).abs() < 1e-4);
        let f = sim.fault_stats().clone();
        assert_eq!((f.dropped_scans, f.world_changes_s.len()), (2, 2));
        // The slip moved the odometry 0.1 m, not the robot; the first kidnap moved the
        // robot, not the odometry; the second would end outside the room and is refused.
        assert_eq!(f.wheel_slips, 1);
        assert!((sim.odometry().pose.x - 1.1).abs() < 1e-12);
        assert_eq!(f.kidnaps.len(), 1);
        assert_eq!(f.kidnaps_skipped, 1);
        let p = sim.true_pose();
        assert!(
            (p.x - 2.0).abs() < 1e-12 && (p.y - 1.5).abs() < 1e-12 && (p.theta - 0.5).abs() < 1e-12
        );
        assert!((f.kidnaps[0].0 - 1.2).abs() < 0.011);
    }
}

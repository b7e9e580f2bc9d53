//! The bridge's tick observer: after each tick it applies what clients published
//! (drive, follow a path, plan to a goal, switch mode, reset odometry) and puts this
//! tick's messages on the bridge's channels in the 2024 types, stamped with the wall
//! clock so that clients applying the old-data rule accept them. It only reads the
//! app for the messages, so a run's results are the same with and without it.

use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::sync::Arc;
use std::time::Instant;

use bevy_app::App;
use crossbeam_channel::Receiver;

use super::channels::wall_clock_us;
use super::modes::{plan_reset, status_mode};
use super::publish::Act;
use super::server::BridgeShared;
use crate::control::Waypoint;
use crate::control::plugin::Mission;
use crate::control::teleop::Teleop;
use crate::core::{Mode, PoseEstimate, SensorInbox, TickClock};
use crate::exploration::ExplorationState;
use crate::exploration::plugin::Exploration;
use crate::geometry::{Pose2, StampedPose};
use crate::lcm::codec::LcmMessage;
use crate::lcm::lidar::{LidarMsg, LidarRay};
use crate::lcm::mbot2024::SlamStatusMsg;
use crate::lcm::slam_types::OccupancyGridMsg;
use crate::lcm::types::PoseMsg;
use crate::mapping::plugin::OccupancyMap;
use crate::output::course_lcm::{app_particles_msg, map_due, path_msg};
use crate::planning::plugin::{PathPlan, PlanStatus};
use crate::run::hooks::TickObserver;
use crate::run::tick_loop::{LoopReport, TickInfo};
use crate::sensor::{Scan, VelocityCommand};
use crate::view::observer::DRIVE_EXPIRY;
use crate::view::status::SourceKind;

/// Watches a run for the bridge's clients, and steers it with what they publish.
pub struct BridgeObserver {
    shared: Arc<BridgeShared>,
    acts: Receiver<Act>,
    source: SourceKind,
    /// The map file SLAM_STATUS names.
    map_path: String,
    /// True while switched to idle (MBOT_SYSTEM_RESET 99).
    idle: bool,
    /// When the held drive command arrived (wall clock: it is the client's).
    drive_at: Option<Instant>,
    /// The planner's plan count when CONTROLLER_PATH was last put.
    plans_sent: Option<u64>,
    /// The path being driven (the planner's, the task's or a client's), put again once
    /// a second for clients that subscribed after it was sent.
    path: Vec<(f64, f64)>,
    /// Odometry reset: the raw odometry pose then, and the pose it was reset to.
    odometry_reset: Option<(Pose2, Pose2)>,
    /// The latest raw odometry pose.
    odometry: Option<Pose2>,
    /// Requests refused, by reason (each logged the first time).
    refused: BTreeMap<String, u64>,
}

impl BridgeObserver {
    /// An observer for `shared`'s clients, taking `acts`; SLAM_STATUS names `map_path`.
    pub fn new(
        shared: Arc<BridgeShared>,
        acts: Receiver<Act>,
        source: SourceKind,
        map_path: String,
    ) -> Self {
        Self {
            shared,
            acts,
            source,
            map_path,
            idle: false,
            drive_at: None,
            plans_sent: None,
            path: Vec::new(),
            odometry_reset: None,
            odometry: None,
            refused: BTreeMap::new(),
        }
    }

    fn refuse(&mut self, why: String) {
        let n = self.refused.entry(why.clone()).or_insert(0);
        if *n == 0 {
            eprintln!("bridge: refused: {why}");
        }
        *n += 1;
    }

    fn put(&self, channel: &str, dtype: &'static str, bytes: Vec<u8>, utime: i64) {
        self.shared.channels.put(channel, dtype, bytes, utime);
    }

    /// Carries out one client request between ticks.
    fn apply(&mut self, app: &mut App, act: Act) {
        let steers = !matches!(act, Act::Reset { .. } | Act::OdometryReset(..));
        if steers && !self.source.drivable() {
            return self.refuse(format!("a {:?} source cannot be driven", self.source));
        }
        let w = app.world_mut();
        let exploring = w
            .resource::<Exploration>()
            .state()
            .is_some_and(|s| !matches!(s, ExplorationState::Completed | ExplorationState::Failed));
        match act {
            Act::Drive { vx, wz } => {
                w.resource_mut::<Teleop>().command = Some(VelocityCommand {
                    linear_mps: vx,
                    angular_radps: wz,
                });
                self.drive_at = Some(Instant::now());
            }
            Act::FollowPath(poses) if poses.is_empty() => {
                w.resource_mut::<PathPlan>().clear();
                w.resource_mut::<Mission>().replace(Vec::new());
                w.resource_mut::<Teleop>().command = None;
                self.drive_at = None;
                self.path.clear();
            }
            Act::FollowPath(_) | Act::PlanTo { .. } if exploring => {
                self.refuse("exploring: the explorer chooses the goals".into());
            }
            Act::FollowPath(poses) => {
                // The first pose is the start, as the stock controller reads it.
                let n = poses.len();
                if n < 2 {
                    return self.refuse("a path of one pose (the start) has nowhere to go".into());
                }
                let waypoints = poses[1..]
                    .iter()
                    .enumerate()
                    .map(|(i, &(x, y, theta))| Waypoint {
                        x,
                        y,
                        theta: (i + 2 == n).then_some(theta),
                    })
                    .collect();
                w.resource_mut::<PathPlan>().clear();
                w.resource_mut::<Mission>().replace(waypoints);
                w.resource_mut::<Teleop>().command = None;
                self.drive_at = None;
                self.path = poses.iter().map(|&(x, y, _)| (x, y)).collect();
            }
            Act::PlanTo { x, y, require_plan } => {
                let g = w.resource::<OccupancyMap>().grid.geometry;
                if !g.contains(g.cell_of(x, y)) {
                    return self.refuse(format!("PATH_REQUEST ({x:.2}, {y:.2}) is off the map"));
                }
                w.resource_mut::<Teleop>().command = None;
                self.drive_at = None;
                let goal = Waypoint { x, y, theta: None };
                if require_plan {
                    w.resource_mut::<PathPlan>().set_goal(goal);
                } else {
                    w.resource_mut::<PathPlan>().clear();
                    w.resource_mut::<Mission>().replace(vec![goal]);
                }
            }
            Act::Reset {
                slam_mode,
                retain_pose,
            } => {
                let mode = *w.resource::<Mode>();
                let state = w.resource::<PoseEstimate>().state;
                match plan_reset(mode, slam_mode, retain_pose, state) {
                    Ok(plan) => {
                        if plan.clear_map {
                            let mut map = w.resource_mut::<OccupancyMap>();
                            map.grid.cells.fill(0);
                            map.version += 1;
                        }
                        *w.resource_mut::<Mode>() = plan.mode;
                        self.idle = plan.idle;
                        eprintln!("bridge: MBOT_SYSTEM_RESET {slam_mode}: {}", plan.words);
                    }
                    Err(e) => self.refuse(format!("MBOT_SYSTEM_RESET {slam_mode}: {e}")),
                }
            }
            Act::OdometryReset(x, y, theta) => {
                let at = self.odometry.unwrap_or_default();
                self.odometry_reset = Some((at, Pose2::new(x, y, theta)));
            }
        }
    }

    /// This tick's messages, on the bridge's channels.
    fn publish(&mut self, app: &App, first: bool) {
        let now = wall_clock_us();
        let w = app.world();
        let mode = *w.resource::<Mode>();
        let status = SlamStatusMsg {
            utime: now,
            slam_mode: status_mode(mode, self.idle),
            map_path: self.map_path.clone(),
        };
        self.put("SLAM_STATUS", "slam_status_t", status.encode(), now);
        let pose_msg = |p: Pose2| PoseMsg::from_stamped(&StampedPose { t: 0.0, pose: p });
        let stamped = |p: Pose2| PoseMsg {
            utime: now,
            ..pose_msg(p)
        };
        let estimate = w.resource::<PoseEstimate>();
        if estimate.fresh && !self.idle {
            self.put(
                "SLAM_POSE",
                "pose2D_t",
                stamped(estimate.pose).encode(),
                now,
            );
            if let Some(mut p) = app_particles_msg(app, 0.0) {
                p.utime = now;
                for q in &mut p.particles {
                    q.pose.utime = now;
                    q.parent_pose.utime = now;
                }
                self.put("SLAM_PARTICLES", "particles_t", p.encode(), now);
            }
        }
        let inbox = w.resource::<SensorInbox>();
        if let Some(o) = inbox.odometry.last() {
            self.odometry = Some(o.pose);
            let shown = match self.odometry_reset {
                Some((at, to)) => to.compose(&at.relative(&o.pose)),
                None => o.pose,
            };
            self.put("MBOT_ODOMETRY", "pose2D_t", stamped(shown).encode(), now);
        }
        for s in &inbox.scans {
            self.put("LIDAR", "lidar_t", lidar_2024(s, now).encode(), now);
        }
        if let Some(t) = inbox.truth.last() {
            self.put("TRUE_POSE", "pose2D_t", stamped(t.pose).encode(), now);
        }
        let each_second = first || map_due(w.resource::<TickClock>().tick);
        if !self.idle && each_second {
            let g = OccupancyGridMsg::from_grid(&w.resource::<OccupancyMap>().grid, now);
            self.put("SLAM_MAP", "occupancy_grid_t", g.encode(), now);
        }
        let plan = w.resource::<PathPlan>();
        if first && plan.plans == 0 {
            // At the start (clients subscribe to CONTROLLER_PATH only once it has had a
            // message): the task's waypoints from the start pose, or empty.
            let mission = w.resource::<Mission>();
            self.path.clear();
            if !mission.waypoints.is_empty() {
                let p = estimate.pose_now;
                self.path.push((p.x, p.y));
                self.path
                    .extend(mission.waypoints.iter().map(|w| (w.x, w.y)));
            }
            self.plans_sent = Some(0);
        } else if self.plans_sent != Some(plan.plans) {
            // A new plan; a goal that could not be planned is answered, as the stock
            // planner does, with the start pose alone.
            self.path = match plan.status {
                PlanStatus::Failed(_) => vec![(estimate.pose_now.x, estimate.pose_now.y)],
                _ => plan.path.clone(),
            };
            self.plans_sent = Some(plan.plans);
        } else if !each_second {
            return;
        }
        self.put(
            "CONTROLLER_PATH",
            "path2D_t",
            stamped_path(&self.path, now),
            now,
        );
    }
}

fn stamped_path(points: &[(f64, f64)], utime: i64) -> Vec<u8> {
    let mut m = path_msg(points, 0.0);
    m.utime = utime;
    m.path.iter_mut().for_each(|p| p.utime = utime);
    m.encode()
}

/// A scan as the 2024 lidar driver sends it: thetas counter-clockwise in (0, 2π],
/// ascending, stamped `utime` (each beam's time after it).
pub fn lidar_2024(scan: &Scan, utime: i64) -> LidarMsg {
    let tau = std::f64::consts::TAU;
    let mut rays: Vec<LidarRay> = scan
        .beams
        .iter()
        .map(|b| {
            let t = f64::from(b.angle_rad).rem_euclid(tau);
            LidarRay {
                range: b.range_m,
                theta: if t == 0.0 { tau as f32 } else { t as f32 },
                time: utime.saturating_add((f64::from(b.dt_s) * 1e6).round() as i64),
                intensity: 0.0,
            }
        })
        .collect();
    rays.sort_by(|a, b| a.theta.total_cmp(&b.theta));
    LidarMsg { utime, rays }
}

impl TickObserver for BridgeObserver {
    fn after_tick(&mut self, app: &mut App, info: &TickInfo) -> ControlFlow<()> {
        while let Ok(act) = self.acts.try_recv() {
            self.apply(app, act);
        }
        if self.drive_at.is_some_and(|t| t.elapsed() > DRIVE_EXPIRY) {
            app.world_mut().resource_mut::<Teleop>().command = None;
            self.drive_at = None;
        }
        self.publish(app, info.ticks == 1);
        ControlFlow::Continue(())
    }

    fn finished(&mut self, _app: &mut App, _report: &LoopReport) {
        // The stock SLAM's last status on shutdown.
        let now = wall_clock_us();
        let status = SlamStatusMsg {
            utime: now,
            slam_mode: crate::lcm::mbot2024::slam_mode::INVALID,
            map_path: self.map_path.clone(),
        };
        self.put("SLAM_STATUS", "slam_status_t", status.encode(), now);
        let refused: u64 = self.refused.values().sum();
        eprintln!(
            "bridge: {} malformed messages, {} connections closed for flooding, {refused} requests refused",
            self.shared
                .malformed
                .load(std::sync::atomic::Ordering::Relaxed),
            self.shared
                .flooded
                .load(std::sync::atomic::Ordering::Relaxed),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensor::Beam;

    #[test]
    fn lidar_thetas_are_counter_clockwise_in_zero_to_two_pi() {
        let beam = |a: f32| Beam {
            range_m: 1.0,
            angle_rad: a,
            dt_s: 0.0,
        };
        let scan = Scan {
            time_s: 0.0,
            beams: vec![beam(0.0), beam(-0.5), beam(0.5)],
        };
        let m = lidar_2024(&scan, 10);
        let thetas: Vec<f32> = m.rays.iter().map(|r| r.theta).collect();
        let tau = std::f32::consts::TAU;
        assert!((thetas[0] - 0.5).abs() < 1e-6);
        assert!((thetas[1] - (tau - 0.5)).abs() < 1e-5);
        assert_eq!(thetas[2], tau);
        assert_eq!(m.utime, 10);
    }
}

//! The 2024 MBot's messages of a run after each tick (section 2.2 of
//! `../shared/docs/mbot-stack-2024.md`), as the stock SLAM, drivers and planner would
//! send them: SLAM_STATUS; SLAM_POSE and SLAM_PARTICLES at each new estimate;
//! MBOT_ODOMETRY; LIDAR (thetas counter-clockwise); TRUE_POSE in simulation (the
//! odometry and truth on one clock with the scans, [`OneClock`]); SLAM_MAP once a
//! second; CONTROLLER_PATH at the start (the task's waypoints, or empty), at each new
//! plan and once a second. Every utime is the wall clock, µs. Reading only.

use bevy_app::App;

use super::modes::status_mode;
use super::steer::Steering;
use crate::control::plugin::Mission;
use crate::core::{Mode, PoseEstimate, SensorInbox, TickClock};
use crate::exploration::ExplorationState;
use crate::geometry::{Pose2, StampedPose};
use crate::lcm::codec::LcmMessage;
use crate::lcm::lidar::{LidarMsg, LidarRay};
use crate::lcm::mbot2024::SlamStatusMsg;
use crate::lcm::slam_types::OccupancyGridMsg;
use crate::lcm::types::PoseMsg;
use crate::mapping::plugin::OccupancyMap;
use crate::output::course_lcm::{app_particles_msg, map_due, path_msg};
use crate::output::one_clock::OneClock;
use crate::planning::plugin::{PathPlan, PlanStatus};
use crate::sensor::Scan;

/// EXPLORATION_STATUS's (state, status) for the explorer in `state`: STATE_* 0
/// initializing, 1 exploring, 2 returning home, 3 completed, 4 failed; STATUS_* 0 in
/// progress, 1 complete, 2 failed. Home with frontiers given up is completed.
pub fn exploration_status(state: ExplorationState) -> (i8, i8) {
    match state {
        ExplorationState::Initializing => (0, 0),
        ExplorationState::Exploring => (1, 0),
        ExplorationState::ReturningHome => (2, 0),
        ExplorationState::Completed | ExplorationState::FrontiersUnreachable => (3, 1),
        ExplorationState::Failed => (4, 2),
    }
}

/// One message: channel, type, LCM bytes.
pub type Message2024 = (&'static str, &'static str, Vec<u8>);

/// The message set's memory between ticks.
#[derive(Debug)]
pub struct Messages2024 {
    /// The map file SLAM_STATUS names.
    map_path: String,
    /// The planner's plan count when CONTROLLER_PATH was last sent.
    plans_sent: Option<u64>,
    /// The path being driven (the planner's, the task's or a client's).
    path: Vec<(f64, f64)>,
    /// The odometry and poses delivered ahead of the scans.
    clock: OneClock,
}

impl Messages2024 {
    /// SLAM_STATUS will name `map_path`.
    pub fn new(map_path: String) -> Self {
        Self {
            map_path,
            plans_sent: None,
            path: Vec::new(),
            clock: OneClock::default(),
        }
    }

    /// The SLAM_STATUS stock SLAM sends as it shuts down (mode -1).
    pub fn shutdown_status(&self, now: i64) -> Message2024 {
        let status = SlamStatusMsg {
            utime: now,
            slam_mode: crate::lcm::mbot2024::slam_mode::INVALID,
            map_path: self.map_path.clone(),
        };
        ("SLAM_STATUS", "slam_status_t", status.encode())
    }

    /// This tick's messages, stamped `now` (`first`: the run's first tick).
    pub fn collect(
        &mut self,
        app: &App,
        steering: &mut Steering,
        first: bool,
        now: i64,
    ) -> Vec<Message2024> {
        let mut out: Vec<Message2024> = Vec::new();
        let mut put = |channel, dtype, bytes| out.push((channel, dtype, bytes));
        let w = app.world();
        let mode = *w.resource::<Mode>();
        let status = SlamStatusMsg {
            utime: now,
            slam_mode: status_mode(mode, steering.idle),
            map_path: self.map_path.clone(),
        };
        put("SLAM_STATUS", "slam_status_t", status.encode());
        let pose_msg = |p: Pose2| PoseMsg::from_stamped(&StampedPose { t: 0.0, pose: p });
        let stamped = |p: Pose2| PoseMsg {
            utime: now,
            ..pose_msg(p)
        };
        let estimate = w.resource::<PoseEstimate>();
        if estimate.fresh && !steering.idle {
            put("SLAM_POSE", "pose2D_t", stamped(estimate.pose).encode());
            if let Some(mut p) = app_particles_msg(app, 0.0) {
                p.utime = now;
                for q in &mut p.particles {
                    q.pose.utime = now;
                    q.parent_pose.utime = now;
                }
                put("SLAM_PARTICLES", "particles_t", p.encode());
            }
        }
        let inbox = w.resource::<SensorInbox>();
        let shown = self.clock.take(inbox);
        if let Some(o) = shown.odometry.last() {
            steering.odometry = Some(o.pose);
            let shown = steering.shown_odometry(o.pose);
            put("MBOT_ODOMETRY", "pose2D_t", stamped(shown).encode());
        }
        for s in &inbox.scans {
            put("LIDAR", "lidar_t", lidar_2024(s, now).encode());
        }
        if let Some(t) = shown.truth.last() {
            put("TRUE_POSE", "pose2D_t", stamped(t.pose).encode());
        }
        let each_second = first || map_due(w.resource::<TickClock>().tick);
        if !steering.idle && each_second {
            let g = OccupancyGridMsg::from_grid(&w.resource::<OccupancyMap>().grid, now);
            put("SLAM_MAP", "occupancy_grid_t", g.encode());
        }
        let plan = w.resource::<PathPlan>();
        if let Some(p) = steering.new_path.take() {
            self.path = p;
        } else if first && plan.plans == 0 {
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
            return out;
        }
        put("CONTROLLER_PATH", "path2D_t", stamped_path(&self.path, now));
        out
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

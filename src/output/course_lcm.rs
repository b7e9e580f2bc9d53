//! The stack's state in the MBot course's LCM messages, for the two places that speak
//! LCM: `slam.log` ([`super::slam_log`]) and the live publisher (`--lcm`,
//! `bridge::lcm_live`). Reading only: building messages never changes a run.
//!
//! Stamps are the recording clock's (the estimate's, the scan's, the odometry's), as
//! the course's own code stamps them; the map and the path carry the latest
//! estimate's time.

use bevy_app::App;

use crate::core::schedule::TICK_PERIOD_S;
use crate::core::{PoseEstimate, SensorInbox, TickClock};
use crate::geometry::StampedPose;
use crate::lcm::codec::{LcmMessage, seconds_to_utime as micros};
use crate::lcm::lidar::LidarMsg;
use crate::lcm::slam_types::{OccupancyGridMsg, ParticleMsg, ParticlesMsg, RobotPathMsg};
use crate::lcm::types::PoseMsg;
use crate::localization::particles::Particles;
use crate::localization::plugin::ParticleSet;
use crate::mapping::plugin::OccupancyMap;
use crate::output::one_clock::OneClock;
use crate::output::record::RunRecord;
use crate::planning::plugin::PathPlan;

/// An encoded message and its channel.
pub type ChannelMessage = (&'static str, Vec<u8>);

/// True on the ticks that carry SLAM_MAP: the first, then once a second (the maps of a
/// run are the same whoever listens, and `slam.log` holds the same ones).
pub fn map_due(tick: u64) -> bool {
    let per_second = (1.0 / TICK_PERIOD_S).round().max(1.0) as u64;
    tick % per_second == 1 % per_second
}

/// The time of the run's latest estimate, s (0 before the first).
pub fn latest_estimate_s(app: &App) -> f64 {
    app.world()
        .resource::<RunRecord>()
        .estimates
        .last()
        .map_or(0.0, |p| p.t)
}

/// SLAM_PARTICLES: every particle at time `t` (the course's `parent_pose` is not kept
/// by this filter: the particle's own pose stands for it).
pub fn particles_msg(particles: &Particles, t: f64) -> ParticlesMsg {
    ParticlesMsg {
        utime: micros(t),
        particles: (0..particles.len())
            .map(|i| {
                let pose = PoseMsg::from_stamped(&StampedPose {
                    t,
                    pose: particles.pose(i),
                });
                ParticleMsg {
                    pose,
                    parent_pose: pose,
                    weight: particles.weight[i],
                }
            })
            .collect(),
    }
}

/// SLAM_PARTICLES of the app at `t`, or none without a filter (mapping mode).
pub fn app_particles_msg(app: &App, t: f64) -> Option<ParticlesMsg> {
    let set = app.world().get_resource::<ParticleSet>()?;
    Some(particles_msg(&set.0, t))
}

/// SLAM_MAP: the map as it is, stamped `t`.
pub fn map_msg(app: &App, t: f64) -> OccupancyGridMsg {
    OccupancyGridMsg::from_grid(&app.world().resource::<OccupancyMap>().grid, micros(t))
}

/// CONTROLLER_PATH: the planned path's points, stamped `t` (headings 0: the plan has
/// none; the controller turns toward each point).
pub fn path_msg(path: &[(f64, f64)], t: f64) -> RobotPathMsg {
    let utime = micros(t);
    RobotPathMsg {
        utime,
        path: path
            .iter()
            .map(|&(x, y)| PoseMsg {
                utime,
                x: x as f32,
                y: y as f32,
                theta: 0.0,
            })
            .collect(),
    }
}

/// The messages of each tick, for a live listener: SLAM_POSE and SLAM_PARTICLES at
/// each new estimate, every LIDAR the source delivered and every ODOMETRY and TRUE_POSE
/// on one clock with the scans ([`OneClock`]),
/// SLAM_MAP on [`map_due`] ticks, and CONTROLLER_PATH when a new plan is made (and with
/// each map while there is one, for listeners that joined late).
#[derive(Debug, Default)]
pub struct TickMessages {
    /// The planner's plan count when the path was last sent.
    plans_sent: Option<u64>,
    /// The odometry and poses delivered ahead of the scans.
    clock: OneClock,
}

impl TickMessages {
    /// This tick's messages, encoded, in the order above.
    pub fn collect(&mut self, app: &App) -> Vec<ChannelMessage> {
        let w = app.world();
        let mut out = Vec::new();
        let estimate = w.resource::<PoseEstimate>();
        if estimate.fresh {
            let e = StampedPose {
                t: estimate.time_s,
                pose: estimate.pose,
            };
            out.push(("SLAM_POSE", PoseMsg::from_stamped(&e).encode()));
            if let Some(p) = app_particles_msg(app, e.t) {
                out.push(("SLAM_PARTICLES", p.encode()));
            }
        }
        let inbox = w.resource::<SensorInbox>();
        let shown = self.clock.take(inbox);
        for s in &inbox.scans {
            out.push(("LIDAR", LidarMsg::from_scan(s).encode()));
        }
        for o in &shown.odometry {
            let p = StampedPose {
                t: o.time_s,
                pose: o.pose,
            };
            out.push(("ODOMETRY", PoseMsg::from_stamped(&p).encode()));
        }
        for p in &shown.truth {
            out.push(("TRUE_POSE", PoseMsg::from_stamped(p).encode()));
        }
        let t = latest_estimate_s(app);
        let with_map = map_due(w.resource::<TickClock>().tick);
        if with_map {
            out.push(("SLAM_MAP", map_msg(app, t).encode()));
        }
        let plan = w.resource::<PathPlan>();
        let new_plan = self.plans_sent != Some(plan.plans) && plan.plans > 0;
        if new_plan || (with_map && !plan.path.is_empty()) {
            out.push(("CONTROLLER_PATH", path_msg(&plan.path, t).encode()));
            self.plans_sent = Some(plan.plans);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_are_due_on_the_first_tick_then_once_a_second() {
        let due: Vec<u64> = (0..35).filter(|&t| map_due(t)).collect();
        assert_eq!(due, [1, 11, 21, 31]);
    }

    #[test]
    fn particles_and_paths_keep_every_point_and_the_stamp() {
        let p = Particles {
            x: vec![1.0, 2.0],
            y: vec![-1.0, 0.5],
            theta: vec![0.25, -0.5],
            weight: vec![0.75, 0.25],
        };
        let m = particles_msg(&p, 2.5);
        assert_eq!(m.utime, 2_500_000);
        assert_eq!(m.particles.len(), 2);
        assert_eq!(
            (m.particles[1].pose.x, m.particles[1].pose.theta),
            (2.0, -0.5)
        );
        assert_eq!(m.particles[0].weight, 0.75);
        assert_eq!(ParticlesMsg::decode(&m.encode()).unwrap(), m);
        let path = path_msg(&[(0.0, 0.0), (1.5, -2.0)], 1.0);
        assert_eq!(path.path.len(), 2);
        assert_eq!((path.path[1].x, path.path[1].y), (1.5, -2.0));
        assert_eq!(path.path[1].utime, 1_000_000);
    }
}

//! What the course's software asks of a run, carried out between ticks with the stock
//! programs' rules (`../shared/docs/mbot-stack-2024.md`, sections 3-4): drive (held
//! until commands stop), follow a path (its first pose is the start), plan to a goal,
//! switch mode, restart the odometry clients read. Shared by the bridge and by LCM in.

use std::collections::BTreeMap;
use std::time::Instant;

use bevy_app::App;

use super::modes::plan_reset;
use super::publish::Act;
use crate::control::Waypoint;
use crate::control::plugin::Mission;
use crate::control::teleop::Teleop;
use crate::core::{Mode, PoseEstimate};
use crate::exploration::ExplorationState;
use crate::exploration::plugin::Exploration;
use crate::geometry::Pose2;
use crate::mapping::plugin::OccupancyMap;
use crate::planning::plugin::PathPlan;
use crate::sensor::VelocityCommand;
use crate::view::status::SourceKind;

/// A held velocity command stops this long after the last one arrived: the Web App
/// repeats its command every 100 ms while a key is held, so two may be lost, and the
/// robot stands still within 0.6 s of the last (issue 22).
pub const DRIVE_EXPIRY: std::time::Duration = std::time::Duration::from_millis(300);

/// The state of a run's steering by outside programs.
#[derive(Debug)]
pub struct Steering {
    source: SourceKind,
    /// Who steers, in the log's words (`bridge`, `lcm`).
    who: &'static str,
    /// True while switched to idle (MBOT_SYSTEM_RESET 99).
    pub idle: bool,
    /// When the held drive command arrived (wall clock: it is the client's).
    drive_at: Option<Instant>,
    /// Odometry reset: the raw odometry pose then, and the pose it was reset to.
    odometry_reset: Option<(Pose2, Pose2)>,
    /// The latest raw odometry pose.
    pub odometry: Option<Pose2>,
    /// A path a client sent, to be shown as the path being driven (taken once).
    pub new_path: Option<Vec<(f64, f64)>>,
    /// Requests refused, by reason (each logged the first time).
    refused: BTreeMap<String, u64>,
}

impl Steering {
    /// Steering of a `source` run by `who`.
    pub fn new(source: SourceKind, who: &'static str) -> Self {
        Self {
            source,
            who,
            idle: false,
            drive_at: None,
            odometry_reset: None,
            odometry: None,
            new_path: None,
            refused: BTreeMap::new(),
        }
    }

    fn refuse(&mut self, why: String) {
        let n = self.refused.entry(why.clone()).or_insert(0);
        if *n == 0 {
            eprintln!("{}: refused: {why}", self.who);
        }
        *n += 1;
    }

    /// Requests refused so far.
    pub fn refused(&self) -> u64 {
        self.refused.values().sum()
    }

    /// The odometry `raw` as clients see it, after their resets.
    pub fn shown_odometry(&self, raw: Pose2) -> Pose2 {
        match self.odometry_reset {
            Some((at, to)) => to.compose(&at.relative(&raw)),
            None => raw,
        }
    }

    /// Ends a held drive [`DRIVE_EXPIRY`] after its last command.
    pub fn expire(&mut self, app: &mut App) {
        if self.drive_at.is_some_and(|t| t.elapsed() > DRIVE_EXPIRY) {
            app.world_mut().resource_mut::<Teleop>().command = None;
            self.drive_at = None;
        }
    }

    /// Carries out one client request between ticks.
    pub fn apply(&mut self, app: &mut App, act: Act) {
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
                self.new_path = Some(Vec::new());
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
                self.new_path = Some(poses.iter().map(|&(x, y, _)| (x, y)).collect());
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
                        eprintln!(
                            "{}: MBOT_SYSTEM_RESET {slam_mode}: {}",
                            self.who, plan.words
                        );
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
}

//! The status panel's figures (and `GET /api/status`): read from the app after a tick.

use bevy_app::App;
use serde::Serialize;

use crate::control::plugin::Mission;
use crate::control::teleop::Teleop;
use crate::core::{Mode, PoseEstimate, TickClock};
use crate::exploration::plugin::Exploration;
use crate::geometry::Pose2;
use crate::hardware::plugin::HardwareStatus;
use crate::localization::plugin::FilterHealth;
use crate::mapping::plugin::OccupancyMap;
use crate::planning::plugin::{PathPlan, PlanStatus};
use crate::run::tick_loop::TickInfo;
use crate::sim::plugin::SimState;

/// What the stack is fed by.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SourceKind {
    /// `botlab run`: the simulator (goals and Drive Mode drive it).
    Sim,
    /// `botlab replay`: a log (nothing to steer; pause, step and speed only).
    Replay,
    /// `botlab robot`: the MBot (goals and Drive Mode; no pace: it is real time).
    Robot,
    /// `botlab view DIR`: a finished run's files (the time slider only).
    Recorded,
}

impl SourceKind {
    /// True when goals and Drive Mode move a robot.
    pub fn drivable(self) -> bool {
        matches!(self, Self::Sim | Self::Robot)
    }
}

/// A pose on the wire.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct PoseJson {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading, rad.
    pub theta: f64,
}

impl From<Pose2> for PoseJson {
    fn from(p: Pose2) -> Self {
        Self {
            x: p.x,
            y: p.y,
            theta: p.theta,
        }
    }
}

/// The status panel.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Status {
    /// What feeds the stack.
    pub source: SourceKind,
    /// Time of the last tick, s.
    pub time_s: f64,
    /// Ticks run.
    pub tick: u64,
    /// The pose estimate now.
    pub pose: PoseJson,
    /// The simulator's true pose (sim only).
    pub true_pose: Option<PoseJson>,
    /// Tracking / Searching / Lost.
    pub state: String,
    /// Slam / Localization / Mapping (the toggles switch between the first two).
    pub mode: String,
    /// The map's version: it goes up with every scan inserted (still in localization).
    pub map_version: u64,
    /// Particles (0 in mapping mode).
    pub particles: usize,
    /// Effective sample size at the last weighed scan.
    pub neff: f64,
    /// Share of beams fitting the map at the last weighed scan.
    pub fit: f64,
    /// The last tick's schedule time, ms.
    pub tick_ms: f64,
    /// Ticks longer than the period so far.
    pub overruns: u64,
    /// The explorer's state, when exploring.
    pub exploration: Option<String>,
    /// Running / Completed / Idle, and the waypoints left.
    pub mission: String,
    /// Waypoints not reached yet.
    pub waypoints_left: usize,
    /// Idle / Pending / Planned / the reason there is no path.
    pub plan: String,
    /// The goal being planned to.
    pub goal: Option<[f64; 2]>,
    /// True while a Drive Mode command is held.
    pub teleop: bool,
    /// Collisions of the simulated robot (sim only).
    pub collisions: Option<u64>,
    /// The robot's links: board and lidar ports open (robot only; none: not heard of).
    pub links: Option<Links>,
}

/// The robot's link health.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Links {
    /// The control board's port is open.
    pub board_up: Option<bool>,
    /// The lidar's port is open.
    pub lidar_up: Option<bool>,
}

/// How a plan stands, in words.
pub fn plan_words(status: PlanStatus) -> String {
    match status {
        PlanStatus::Idle => "Idle".into(),
        PlanStatus::Pending => "Pending".into(),
        PlanStatus::Planned => "Planned".into(),
        PlanStatus::Failed(r) => format!("no path: {r}"),
    }
}

/// The status after a tick (`info`: the tick's timing; none outside the loop).
pub fn read_status(app: &App, source: SourceKind, info: Option<&TickInfo>) -> Status {
    let w = app.world();
    let clock = w.resource::<TickClock>();
    let estimate = w.resource::<PoseEstimate>();
    let health = w.get_resource::<FilterHealth>();
    let mission = w.resource::<Mission>();
    let plan = w.resource::<PathPlan>();
    let sim = w.get_resource::<SimState>();
    Status {
        source,
        time_s: clock.time_s,
        tick: clock.tick,
        pose: estimate.pose_now.into(),
        true_pose: sim.map(|s| s.sim.true_pose().into()),
        state: format!("{:?}", estimate.state),
        mode: format!("{:?}", w.resource::<Mode>()),
        map_version: w.resource::<OccupancyMap>().version,
        particles: health.map_or(0, |h| h.latest.particles),
        neff: health.map_or(0.0, |h| h.latest.neff),
        fit: health.map_or(0.0, |h| h.latest.fit),
        tick_ms: info.map_or(0.0, |i| i.took_s * 1e3),
        overruns: info.map_or(0, |i| i.overruns),
        exploration: w
            .resource::<Exploration>()
            .state()
            .map(|s| format!("{s:?}")),
        mission: format!("{:?}", mission.status),
        waypoints_left: mission.waypoints.len().saturating_sub(mission.index),
        plan: plan_words(plan.status),
        goal: plan.goal.map(|g| [g.x, g.y]),
        teleop: w.resource::<Teleop>().command.is_some(),
        collisions: sim.map(|s| s.sim.collision_count()),
        links: w.get_resource::<HardwareStatus>().map(|h| Links {
            board_up: h.board_up,
            lidar_up: h.lidar_up,
        }),
    }
}

//! What the explorer's state machine holds and exchanges: where the exploration stands,
//! what the explorer is told of the robot each tick and what it decides, and its records
//! of failed approach points and of the frontiers left at the end.

use serde::{Deserialize, Serialize};

use super::progress::PathProgress;
use crate::geometry::Pose2;
use crate::planning::astar::NoPathReason;

/// Where the exploration stands (reported in `metrics.json`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum ExplorationState {
    /// Building a first map at the start.
    #[default]
    Initializing,
    /// Driving to frontiers.
    Exploring,
    /// No frontier is left to try: driving home.
    ReturningHome,
    /// Home, and no frontier the planner can reach is left: done.
    Completed,
    /// Home, but frontiers the planner can reach were given up (the robot could not
    /// clear them); they are listed in [`Explorer::given_up`](super::Explorer::given_up).
    FrontiersUnreachable,
    /// Home cannot be reached.
    Failed,
}

impl ExplorationState {
    /// True for the states that end a run.
    pub fn is_final(self) -> bool {
        matches!(
            self,
            Self::Completed | Self::FrontiersUnreachable | Self::Failed
        )
    }
}

/// What the explorer wants done this tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Decision {
    /// Keep going (or stay stopped).
    Continue,
    /// Plan to this goal (position, optional heading).
    GoTo((f64, f64), Option<f64>),
    /// Stop here for now (settling); the run goes on.
    Hold,
    /// Stop: the run is over.
    Stop,
}

/// What the explorer knows of the robot's progress this tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Seconds since the run started.
    pub time_s: f64,
    /// The robot's pose estimate now.
    pub pose: Pose2,
    /// True when the last goal was reached (the mission finished).
    pub arrived: bool,
    /// Why the last plan found no path, if it did not.
    pub plan_failure: Option<NoPathReason>,
    /// The robot's place on the plan it follows, when it follows one.
    pub path: Option<PathProgress>,
}

/// An approach point that failed: where, and how many cells the map knew around it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FailedGoal {
    /// The goal, world metres.
    pub goal: (f64, f64),
    /// Known cells within `retry_radius_m` of it when it failed.
    pub known_near: usize,
}

/// A frontier left when the exploration ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LeftFrontier {
    /// Mean of its cells' centres, world metres.
    pub centroid: (f64, f64),
    /// Its length in cells.
    pub cells: usize,
    /// The planner reaches a goal near it (it was given up after failed attempts);
    /// false: no traversable cell near it is reachable with the clearance.
    pub reachable: bool,
    /// The widest way from the robot to a goal near it: the largest clearance a way
    /// there keeps, m (`planning::widest`); 0 when no way through cells known free
    /// reaches it.
    pub widest_m: f64,
    /// The clearance the planner needed, m (its escape clearance when it has one).
    pub needed_m: f64,
}

impl LeftFrontier {
    /// Why it was left, in a sentence.
    pub fn why(&self) -> String {
        if self.reachable {
            "the planner reaches it, the robot could not clear it".into()
        } else if self.widest_m > 0.0 {
            // A gap of width `2 w` passes a clearance `r` when `w > r`.
            let by = 2.0 * (self.needed_m - self.widest_m);
            format!(
                "too narrow{}: the widest way there keeps {:.3} m from obstacles, the robot needs more than {:.3} m",
                if by > 0.0005 {
                    format!(" by {by:.3} m")
                } else {
                    String::new()
                },
                self.widest_m,
                self.needed_m
            )
        } else {
            "no way through cells known free: unknown or occupied cells lie between".into()
        }
    }
}

/// Why an exploration did not end at home.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum HomeFailure {
    /// The planner finds no path home (`reason`); the robot drove to the reachable pose
    /// nearest home, `nearest_m` from it.
    Unreachable {
        /// The planner's reason.
        reason: String,
        /// Distance from that pose to home, m.
        nearest_m: f64,
    },
    /// Every attempt ended too far from home (`stalls` of them stalled on the way).
    AttemptsSpent {
        /// Attempts made.
        attempts: u32,
        /// Legs that stalled.
        stalls: u32,
        /// Distance from home at the end, by the estimate, m.
        distance_m: f64,
    },
}

impl std::fmt::Display for HomeFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Unreachable { reason, nearest_m } => write!(
                f,
                "home cannot be reached ({reason}); stopped at the reachable pose nearest home, {nearest_m:.3} m from it"
            ),
            Self::AttemptsSpent {
                attempts,
                stalls,
                distance_m,
            } => write!(
                f,
                "{attempts} attempts to drive home ({stalls} stalled) ended {distance_m:.3} m from it"
            ),
        }
    }
}

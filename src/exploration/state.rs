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
}

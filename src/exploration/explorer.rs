//! The Dungeon Explorer's state machine, without ECS: from frontiers and plan outcomes
//! to the next goal.
//!
//! `Initializing` waits for the first scans to build a map around the start; `Exploring`
//! picks the reachable frontier with the lowest path cost ([`choose_target`]), plans to
//! it, and picks again when the robot arrives, the frontier is gone, the periodic
//! re-check finds a better one, or the plan fails (the goal is then blacklisted);
//! with no reachable frontier left it turns to `ReturningHome`, plans to the start pose
//! and stops there: `Completed`, or `Failed` when home cannot be reached.

use serde::{Deserialize, Serialize};

use super::frontier::{
    Frontier, FrontierConfig, FrontierTarget, NoTarget, choose_target, find_frontiers,
};
use crate::geometry::Pose2;
use crate::mapping::OccupancyGrid;
use crate::planning::astar::{AstarConfig, NoPathReason};
use crate::planning::obstacle_distance::{ObstacleDistanceGrid, START_SEARCH_M};

/// The explorer's parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExplorationConfig {
    /// Frontier detection and choice.
    pub frontier: FrontierConfig,
    /// Time spent still at the start to build a first map, s. Default 1.0.
    pub initial_wait_s: f64,
    /// While driving to a frontier, the choice is re-checked this often, s. Default 3.0.
    pub recheck_period_s: f64,
    /// The run is done when the robot stops within this distance of home, m. Default 0.05.
    pub home_tolerance_m: f64,
    /// Attempts to plan home before giving up. Default 5.
    pub home_attempts: u32,
    /// A frontier goal the robot has not come 5 cm closer to for this long is dropped
    /// (blacklisted), s. Default 30.
    pub stall_timeout_s: f64,
}

impl Default for ExplorationConfig {
    fn default() -> Self {
        Self {
            frontier: FrontierConfig::default(),
            initial_wait_s: 1.0,
            recheck_period_s: 3.0,
            home_tolerance_m: 0.05,
            home_attempts: 5,
            stall_timeout_s: 30.0,
        }
    }
}

/// Where the exploration stands (reported in `metrics.json`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum ExplorationState {
    /// Building a first map at the start.
    #[default]
    Initializing,
    /// Driving to frontiers.
    Exploring,
    /// No reachable frontier is left: driving home.
    ReturningHome,
    /// Home, done.
    Completed,
    /// Home cannot be reached.
    Failed,
}

/// What the explorer wants done this tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Decision {
    /// Keep going (or stay stopped).
    Continue,
    /// Plan to this goal (position, optional heading).
    GoTo((f64, f64), Option<f64>),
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
}

/// The explorer.
#[derive(Clone, Debug, Default)]
pub struct Explorer {
    /// Current state.
    pub state: ExplorationState,
    /// Where the robot started (and returns to).
    pub home: Pose2,
    /// Goals found unreachable.
    pub blacklist: Vec<(f64, f64)>,
    /// The frontier target being driven to.
    pub target: Option<FrontierTarget>,
    /// The frontiers found at the last check (for the picture).
    pub frontiers: Vec<Frontier>,
    /// Frontier targets chosen so far.
    pub targets_chosen: u32,
    last_check_s: f64,
    home_attempts: u32,
    /// Closest the robot came to the target, and when.
    closest_m: f64,
    approached_s: f64,
}

impl Explorer {
    /// An explorer that returns to `home`.
    pub fn new(home: Pose2) -> Self {
        Self {
            home,
            ..Default::default()
        }
    }

    /// One decision from the current map, distances and progress.
    pub fn step(
        &mut self,
        map: &OccupancyGrid,
        distances: &ObstacleDistanceGrid,
        progress: &Progress,
        astar: &AstarConfig,
        cfg: &ExplorationConfig,
    ) -> Decision {
        match self.state {
            ExplorationState::Initializing => {
                if progress.time_s >= cfg.initial_wait_s {
                    self.state = ExplorationState::Exploring;
                    return self.choose(map, distances, progress, astar, cfg);
                }
                Decision::Continue
            }
            ExplorationState::Exploring => {
                // Only the goal's own failures blacklist it; a blocked start is the
                // robot's problem and is retried from the nearest clear cell.
                let goal_failed = matches!(
                    progress.plan_failure,
                    Some(
                        NoPathReason::GoalBlocked
                            | NoPathReason::GoalOffGrid
                            | NoPathReason::Unreachable
                    )
                );
                if goal_failed && let Some(t) = self.target.take() {
                    self.blacklist.push(t.goal);
                }
                // A goal reached has shown all it can: a frontier still there is one the
                // robot cannot clear from it (shadowed, or beyond the beams), so it is
                // never chosen again. Likewise a goal not approached for a while.
                if let Some(t) = self.target {
                    let d = progress.pose.distance(&Pose2::new(t.goal.0, t.goal.1, 0.0));
                    if d < self.closest_m - 0.05 {
                        (self.closest_m, self.approached_s) = (d, progress.time_s);
                    }
                    let stalled = progress.time_s - self.approached_s > cfg.stall_timeout_s;
                    if progress.arrived || stalled {
                        self.blacklist.push(t.goal);
                        self.target = None;
                    }
                }
                let due = progress.time_s - self.last_check_s >= cfg.recheck_period_s;
                if progress.arrived
                    || progress.plan_failure.is_some()
                    || self.target.is_none()
                    || due
                {
                    return self.choose(map, distances, progress, astar, cfg);
                }
                Decision::Continue
            }
            ExplorationState::ReturningHome => {
                let at_home = progress.pose.distance(&self.home) <= cfg.home_tolerance_m;
                if progress.arrived && at_home {
                    self.state = ExplorationState::Completed;
                    return Decision::Stop;
                }
                if progress.arrived || progress.plan_failure.is_some() {
                    if self.home_attempts >= cfg.home_attempts {
                        self.state = ExplorationState::Failed;
                        return Decision::Stop;
                    }
                    self.home_attempts += 1;
                    return Decision::GoTo((self.home.x, self.home.y), Some(self.home.theta));
                }
                Decision::Continue
            }
            ExplorationState::Completed | ExplorationState::Failed => Decision::Stop,
        }
    }

    /// Picks the next frontier, or turns home when none is reachable.
    fn choose(
        &mut self,
        map: &OccupancyGrid,
        distances: &ObstacleDistanceGrid,
        progress: &Progress,
        astar: &AstarConfig,
        cfg: &ExplorationConfig,
    ) -> Decision {
        self.last_check_s = progress.time_s;
        self.frontiers = find_frontiers(map, cfg.frontier.min_length_m);
        let mut robot = (progress.pose.x, progress.pose.y);
        if let Some(c) = distances.nearest_traversable(robot, astar.robot_radius_m, START_SEARCH_M)
        {
            robot = distances.geometry().center_of(c);
        }
        match choose_target(
            distances,
            &self.frontiers,
            robot,
            astar,
            &cfg.frontier,
            &self.blacklist,
        ) {
            Ok(t) => {
                // Keep driving when the choice did not change (no replan, no stop-and-turn).
                let same = self.target.is_some_and(|old| old.goal == t.goal)
                    && !progress.arrived
                    && progress.plan_failure.is_none();
                self.target = Some(t);
                if same {
                    Decision::Continue
                } else {
                    self.targets_chosen += 1;
                    (self.closest_m, self.approached_s) = (f64::INFINITY, progress.time_s);
                    Decision::GoTo(t.goal, None)
                }
            }
            Err(NoTarget::NoFrontiers | NoTarget::NoneReachable) => {
                self.target = None;
                self.state = ExplorationState::ReturningHome;
                self.home_attempts = 1;
                Decision::GoTo((self.home.x, self.home.y), Some(self.home.theta))
            }
            // The robot's own cell looks blocked (a wall just mapped beside it): try
            // again next tick, when the estimate or the map has moved on.
            Err(NoTarget::RobotOffGrid | NoTarget::RobotNotTraversable) => Decision::Continue,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{grid_from_rows, room_rows};

    /// A 2 m x 1 m room at 0.05 m: walls on the border, the left half known free, the
    /// right half unknown (so a frontier runs down the middle).
    fn half_known_room() -> OccupancyGrid {
        let rows = room_rows(40, 20, |x, _| if x < 20 { '.' } else { '?' });
        grid_from_rows(&rows, (0.0, 0.0))
    }

    fn progress(t: f64, arrived: bool, failed: bool) -> Progress {
        Progress {
            time_s: t,
            pose: Pose2::new(0.3, 0.5, 0.0),
            arrived,
            plan_failure: failed.then_some(NoPathReason::Unreachable),
        }
    }

    #[test]
    fn explores_a_frontier_then_goes_home_then_completes() {
        let mut map = half_known_room();
        let d = ObstacleDistanceGrid::new(&map);
        let (astar, cfg) = (AstarConfig::default(), ExplorationConfig::default());
        let mut e = Explorer::new(Pose2::new(0.3, 0.5, 0.0));
        assert_eq!(
            e.step(&map, &d, &progress(0.0, false, false), &astar, &cfg),
            Decision::Continue
        );
        // After the wait it heads for the frontier at x = 1 m.
        let Decision::GoTo(goal, None) =
            e.step(&map, &d, &progress(1.0, false, false), &astar, &cfg)
        else {
            panic!()
        };
        assert_eq!(e.state, ExplorationState::Exploring);
        assert!(goal.0 > 0.6 && goal.0 < 1.0, "{goal:?}");
        // The room is now all known: no frontier, so it plans home.
        for c in map.cells.iter_mut() {
            if *c == 0 {
                *c = -100;
            }
        }
        let d = ObstacleDistanceGrid::new(&map);
        let decision = e.step(&map, &d, &progress(5.0, true, false), &astar, &cfg);
        assert_eq!(decision, Decision::GoTo((0.3, 0.5), Some(0.0)));
        assert_eq!(e.state, ExplorationState::ReturningHome);
        assert_eq!(
            e.step(&map, &d, &progress(9.0, true, false), &astar, &cfg),
            Decision::Stop
        );
        assert_eq!(e.state, ExplorationState::Completed);
    }

    #[test]
    fn failed_plans_blacklist_and_unreachable_home_fails() {
        let map = half_known_room();
        let d = ObstacleDistanceGrid::new(&map);
        let (astar, cfg) = (AstarConfig::default(), ExplorationConfig::default());
        let mut e = Explorer::new(Pose2::new(0.3, 0.5, 0.0));
        e.step(&map, &d, &progress(1.0, false, false), &astar, &cfg);
        let first = e.target.unwrap().goal;
        e.step(&map, &d, &progress(1.1, false, true), &astar, &cfg);
        assert_eq!(e.blacklist, vec![first]);
        // Far from home and every plan home fails: Failed after the allowed attempts.
        e.state = ExplorationState::ReturningHome;
        let away = Progress {
            pose: Pose2::new(0.8, 0.5, 0.0),
            ..progress(2.0, false, true)
        };
        for _ in 0..cfg.home_attempts {
            assert!(matches!(
                e.step(&map, &d, &away, &astar, &cfg),
                Decision::GoTo(..)
            ));
        }
        assert_eq!(e.step(&map, &d, &away, &astar, &cfg), Decision::Stop);
        assert_eq!(e.state, ExplorationState::Failed);
    }
}

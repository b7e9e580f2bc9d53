//! The Dungeon Explorer's state machine, without ECS: from frontiers and plan outcomes
//! to the next goal.
//!
//! `Initializing` waits for the first scans to build a map around the start; `Exploring`
//! picks the reachable frontier with the lowest path cost ([`choose_target`]), plans to
//! it, and picks again when the robot arrives, the frontier is gone, the periodic
//! re-check finds a better one, or the goal failed. A goal fails when its plan finds no
//! path, when the robot arrives and the frontier is still there, or when it stalls
//! ([`StallWatch`]: no progress along the path and none of the turn); the failed
//! approach point is excluded (`blacklist_radius_m` around it) and the frontier tried
//! from its next-best point. A frontier with `attempts_per_frontier` failed points near
//! it is given up; a failed point is forgotten, and its frontier tried again, once the
//! map around it has changed (`retry_new_cells` more cells known within
//! `retry_radius_m`). With no frontier left to try, but frontiers left, it first turns
//! round once where it stands and chooses again; then it turns to `ReturningHome`, plans to
//! the start pose, stops, lets the estimate settle `home_settle_s`, and drives again
//! while it is more than `home_tolerance_m` away; at home it ends `Completed` when no
//! frontier the planner can reach remained, `FrontiersUnreachable` when some did (the
//! robot could not clear them), or `Failed` when home cannot be reached.

use serde::{Deserialize, Serialize};

use super::frontier::{
    Frontier, FrontierConfig, FrontierTarget, NoTarget, cheapest, frontier_goals,
};
use super::progress::{PathProgress, StallWatch};
use crate::geometry::Pose2;
use crate::mapping::{Cell, OccupancyGrid};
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
    /// The run is done when the robot has stopped within this distance of home by its
    /// estimate, m. Default 0.02 (the controller's position tolerance).
    pub home_tolerance_m: f64,
    /// Attempts to drive home before giving up. Default 5.
    pub home_attempts: u32,
    /// Once the attempts are spent, a stop within this distance of home (by the
    /// estimate) still ends the run at home; farther is `Failed`, m. Default 0.05.
    pub home_close_enough_m: f64,
    /// Time stopped at home before the estimate is judged, s: the filter weighs a few
    /// more scans taken at rest. Default 1.0.
    pub home_settle_s: f64,
    /// A frontier goal stalls when the robot made no progress along its path and none
    /// of its turn for this long, s. Default 30.
    pub stall_timeout_s: f64,
    /// Progress along the path: the distance left fell this much below its lowest, m.
    /// Default 0.05.
    pub min_progress_m: f64,
    /// Progress of a turn: the turn left fell this much below its lowest, rad.
    /// Default 0.1.
    pub min_turn_progress_rad: f64,
    /// Failed approach points near a frontier before it is given up. Default 3.
    pub attempts_per_frontier: u32,
    /// A failed approach point is forgotten once the map within `retry_radius_m` of it
    /// knows this many more cells than when it failed. Default 20 (0.05 m² at 0.05 m).
    pub retry_new_cells: u32,
    /// Radius around a failed approach point watched for map changes, m. Default 0.6.
    pub retry_radius_m: f64,
}

impl Default for ExplorationConfig {
    fn default() -> Self {
        Self {
            frontier: FrontierConfig::default(),
            initial_wait_s: 1.0,
            recheck_period_s: 3.0,
            home_tolerance_m: 0.02,
            home_attempts: 5,
            home_close_enough_m: 0.05,
            home_settle_s: 1.0,
            stall_timeout_s: 30.0,
            min_progress_m: 0.05,
            min_turn_progress_rad: 0.1,
            attempts_per_frontier: 3,
            retry_new_cells: 20,
            retry_radius_m: 0.6,
        }
    }
}

impl ExplorationConfig {
    /// Checks the values; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        crate::core::config_file::require_positive(&[
            ("frontier.reach_radius_m", self.frontier.reach_radius_m),
            ("recheck_period_s", self.recheck_period_s),
            ("home_tolerance_m", self.home_tolerance_m),
            ("home_close_enough_m", self.home_close_enough_m),
            ("stall_timeout_s", self.stall_timeout_s),
            ("min_progress_m", self.min_progress_m),
            ("min_turn_progress_rad", self.min_turn_progress_rad),
            ("retry_radius_m", self.retry_radius_m),
        ])?;
        crate::core::config_file::require_non_negative(&[
            ("frontier.min_length_m", self.frontier.min_length_m),
            (
                "frontier.blacklist_radius_m",
                self.frontier.blacklist_radius_m,
            ),
            ("initial_wait_s", self.initial_wait_s),
            ("home_settle_s", self.home_settle_s),
        ])?;
        if self.attempts_per_frontier == 0 || self.retry_radius_m > 5.0 {
            return Err(
                "attempts_per_frontier must be at least 1, retry_radius_m at most 5".into(),
            );
        }
        Ok(())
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
    /// No frontier is left to try: driving home.
    ReturningHome,
    /// Home, and no frontier the planner can reach is left: done.
    Completed,
    /// Home, but frontiers the planner can reach were given up (the robot could not
    /// clear them); they are listed in [`Explorer::given_up`].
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

/// The explorer.
#[derive(Clone, Debug, Default)]
pub struct Explorer {
    /// Current state.
    pub state: ExplorationState,
    /// Where the robot started (and returns to).
    pub home: Pose2,
    /// Approach points that failed (forgotten when the map near them changes).
    pub failed: Vec<FailedGoal>,
    /// The frontier target being driven to.
    pub target: Option<FrontierTarget>,
    /// The frontiers found at the last check (for the picture).
    pub frontiers: Vec<Frontier>,
    /// The frontiers left when exploring ended (reachable ones given up, and those out
    /// of the planner's reach).
    pub given_up: Vec<LeftFrontier>,
    /// Frontier targets chosen so far.
    pub targets_chosen: u32,
    /// The state to end in once home.
    outcome: Option<ExplorationState>,
    last_check_s: f64,
    home_attempts: u32,
    /// When the robot stopped at home (settling), s.
    settled_from_s: Option<f64>,
    watch: StallWatch,
    /// Turning in place to look around before giving up (see [`Explorer::choose`]).
    looking: bool,
    /// Looked around since the last frontier target was chosen.
    looked_around: bool,
}

/// Known cells of `map` within `radius_m` of `p`.
fn known_near(map: &OccupancyGrid, p: (f64, f64), radius_m: f64) -> usize {
    let g = &map.geometry;
    let k = (radius_m / g.meters_per_cell).ceil() as i32;
    let c = g.cell_of(p.0, p.1);
    let mut n = 0;
    for dy in -k..=k {
        for dx in -k..=k {
            if f64::from(dx * dx + dy * dy).sqrt() * g.meters_per_cell <= radius_m
                && map
                    .get(Cell::new(c.x + dx, c.y + dy))
                    .is_some_and(|v| v != 0)
            {
                n += 1;
            }
        }
    }
    n
}

/// Where a search for goals starts: the robot's position, or the nearest cell clear
/// under `astar` when a wall just mapped beside it makes its own cell too tight (where
/// the planner starts too).
fn robot_start(distances: &ObstacleDistanceGrid, pose: &Pose2, astar: &AstarConfig) -> (f64, f64) {
    let robot = (pose.x, pose.y);
    match distances.nearest_traversable(robot, astar.robot_radius_m, START_SEARCH_M) {
        Some(c) => distances.geometry().center_of(c),
        None => robot,
    }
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
            ExplorationState::Exploring if self.looking => {
                if progress.arrived || progress.plan_failure.is_some() {
                    self.looking = false;
                    return self.choose(map, distances, progress, astar, cfg);
                }
                Decision::Continue
            }
            ExplorationState::Exploring => {
                // Only the goal's own failures count against it; a blocked start is the
                // robot's problem and is retried from the nearest clear cell.
                let goal_failed = matches!(
                    progress.plan_failure,
                    Some(
                        NoPathReason::GoalBlocked
                            | NoPathReason::GoalOffGrid
                            | NoPathReason::Unreachable
                    )
                );
                // A goal reached has shown all it can: a frontier still there is to be
                // cleared from another point. Likewise a goal the robot stalled on.
                let stalled = self.target.is_some()
                    && self.watch.stalled(
                        progress.time_s,
                        progress.path,
                        cfg.min_progress_m,
                        cfg.min_turn_progress_rad,
                        cfg.stall_timeout_s,
                    );
                if (goal_failed || progress.arrived || stalled)
                    && let Some(t) = self.target.take()
                {
                    self.failed.push(FailedGoal {
                        goal: t.goal,
                        known_near: known_near(map, t.goal, cfg.retry_radius_m),
                    });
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
            ExplorationState::ReturningHome => self.return_home(progress, cfg),
            ExplorationState::Completed
            | ExplorationState::FrontiersUnreachable
            | ExplorationState::Failed => Decision::Stop,
        }
    }

    /// Drives home, settles, and drives again until within the tolerance.
    fn return_home(&mut self, progress: &Progress, cfg: &ExplorationConfig) -> Decision {
        let go_home = Decision::GoTo((self.home.x, self.home.y), Some(self.home.theta));
        // A blocked start is the robot's problem (a wall just mapped beside it), not
        // home's: the planner starts from the nearest clear cell, so plan again without
        // spending an attempt.
        if progress.plan_failure == Some(NoPathReason::StartBlocked) {
            return go_home;
        }
        if progress.plan_failure.is_some() || (progress.arrived && self.settled_from_s.is_none()) {
            if progress.arrived {
                self.settled_from_s = Some(progress.time_s);
                return Decision::Hold;
            }
            return self.home_again(go_home, &progress.pose, cfg);
        }
        if let Some(since) = self.settled_from_s
            && progress.time_s - since >= cfg.home_settle_s
        {
            self.settled_from_s = None;
            if progress.pose.distance(&self.home) <= cfg.home_tolerance_m {
                self.state = self.outcome.unwrap_or(ExplorationState::Completed);
                return Decision::Stop;
            }
            return self.home_again(go_home, &progress.pose, cfg);
        }
        Decision::Continue
    }

    fn home_again(&mut self, go_home: Decision, pose: &Pose2, cfg: &ExplorationConfig) -> Decision {
        if self.home_attempts >= cfg.home_attempts {
            // Out of attempts: at home all the same when near enough (the estimate
            // wanders by a centimetre or two at rest), else home cannot be reached.
            self.state = if pose.distance(&self.home) <= cfg.home_close_enough_m {
                self.outcome.unwrap_or(ExplorationState::Completed)
            } else {
                ExplorationState::Failed
            };
            return Decision::Stop;
        }
        self.home_attempts += 1;
        go_home
    }

    /// Picks the next frontier, or turns home when none is left to try.
    fn choose(
        &mut self,
        map: &OccupancyGrid,
        distances: &ObstacleDistanceGrid,
        progress: &Progress,
        astar: &AstarConfig,
        cfg: &ExplorationConfig,
    ) -> Decision {
        self.last_check_s = progress.time_s;
        self.frontiers = super::frontier::find_frontiers(map, cfg.frontier.min_length_m);
        // Failed points whose surroundings changed are worth another look.
        self.failed.retain(|f| {
            known_near(map, f.goal, cfg.retry_radius_m)
                < f.known_near + cfg.retry_new_cells as usize
        });
        let points: Vec<(f64, f64)> = self.failed.iter().map(|f| f.goal).collect();
        let near = cfg.frontier.reach_radius_m + cfg.frontier.blacklist_radius_m;
        let g = *distances.geometry();
        let given_up = |f: &Frontier| {
            let tries = (points.iter())
                .filter(|p| {
                    f.cells.iter().any(|&c| {
                        let q = g.center_of(c);
                        (q.0 - p.0).hypot(q.1 - p.1) <= near
                    })
                })
                .count();
            tries >= cfg.attempts_per_frontier as usize
        };
        // At the planner's clearance first, then at its escape clearance, with which the
        // planner plans when none exists at the first (a doorway whose jambs mapped a
        // cell thick): what the planner can reach either way is reachable.
        let mut robot_blocked = true;
        let mut reach = *astar;
        for a in std::iter::once(*astar).chain(astar.escape()) {
            reach = a;
            let robot = robot_start(distances, &progress.pose, &a);
            let goals = match frontier_goals(
                distances,
                &self.frontiers,
                robot,
                &a,
                &cfg.frontier,
                &points,
            ) {
                Ok(g) => g,
                Err(NoTarget::RobotOffGrid | NoTarget::RobotNotTraversable) => continue,
                Err(NoTarget::NoFrontiers | NoTarget::NoneReachable) => Vec::new(),
            };
            robot_blocked = false;
            let frontiers = &self.frontiers;
            if let Some(t) = cheapest(&g, &goals, |fi| given_up(&frontiers[fi])) {
                // Keep driving when the choice did not change (no replan, no stop-and-turn).
                let same = self.target.is_some_and(|old| old.goal == t.goal)
                    && !progress.arrived
                    && progress.plan_failure.is_none();
                self.target = Some(t);
                if same {
                    return Decision::Continue;
                }
                self.targets_chosen += 1;
                self.looked_around = false;
                self.watch = StallWatch::new(progress.time_s);
                return Decision::GoTo(t.goal, None);
            }
        }
        // The robot's own cell looks blocked (a wall just mapped beside it): try again
        // next tick, when the estimate or the map has moved on.
        if robot_blocked {
            return Decision::Continue;
        }
        // Nothing left to try, but frontiers remain: turn round once where the robot
        // stands before giving up (a map of a few scans, or one seen from a single
        // heading, can leave the robot's surroundings too unknown to plan through).
        if !self.frontiers.is_empty() && !self.looked_around {
            self.looked_around = true;
            self.looking = true;
            self.target = None;
            let back = crate::geometry::wrap_angle(progress.pose.theta + std::f64::consts::PI);
            return Decision::GoTo((progress.pose.x, progress.pose.y), Some(back));
        }
        // Nothing left to try: which frontiers remain, and could the planner reach them?
        let robot = robot_start(distances, &progress.pose, &reach);
        let reachable = frontier_goals(
            distances,
            &self.frontiers,
            robot,
            &reach,
            &cfg.frontier,
            &[],
        )
        .unwrap_or_else(|_| vec![None; self.frontiers.len()]);
        self.given_up = (self.frontiers.iter().zip(&reachable))
            .map(|(f, r)| LeftFrontier {
                centroid: f.centroid,
                cells: f.cells.len(),
                reachable: r.is_some(),
            })
            .collect();
        self.outcome = Some(if self.given_up.iter().any(|f| f.reachable) {
            ExplorationState::FrontiersUnreachable
        } else {
            ExplorationState::Completed
        });
        self.target = None;
        self.state = ExplorationState::ReturningHome;
        self.home_attempts = 1;
        Decision::GoTo((self.home.x, self.home.y), Some(self.home.theta))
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

    fn at(t: f64, x: f64, arrived: bool, failed: bool) -> Progress {
        Progress {
            time_s: t,
            pose: Pose2::new(x, 0.5, 0.0),
            arrived,
            plan_failure: failed.then_some(NoPathReason::Unreachable),
            path: None,
        }
    }

    fn progress(t: f64, arrived: bool, failed: bool) -> Progress {
        at(t, 0.3, arrived, failed)
    }

    #[test]
    fn a_frontier_behind_a_doorway_tight_for_the_clearance_is_reached_by_the_escape() {
        // Arrange: 2 m x 1 m, a wall at x = 0.5 m with a 5-cell (0.25 m) doorway, known
        // free up to x = 1 m, unknown beyond; the doorway passes 0.12 m but not 0.15 m.
        let rows = room_rows(40, 20, |x, y| match x {
            10 if !(8..13).contains(&y) => '#',
            x if x < 20 => '.',
            _ => '?',
        });
        let map = grid_from_rows(&rows, (0.0, 0.0));
        let d = ObstacleDistanceGrid::new(&map);
        let cfg = ExplorationConfig::default();
        let tight = AstarConfig {
            robot_radius_m: 0.15,
            ..AstarConfig::default()
        };
        let escape = AstarConfig {
            escape_radius_m: Some(0.12),
            ..tight
        };
        for (astar, reaches) in [(tight, false), (escape, true)] {
            let mut e = Explorer::new(Pose2::new(0.25, 0.5, 0.0));
            e.step(&map, &d, &at(0.0, 0.25, false, false), &astar, &cfg);
            // Act: the first choice after the wait.
            let decision = e.step(&map, &d, &at(1.0, 0.25, false, false), &astar, &cfg);
            // Assert: without the escape it can only look round where it stands; with
            // it, it heads through the doorway for the frontier at x = 1 m.
            match decision {
                Decision::GoTo(goal, None) => {
                    assert!(reaches && goal.0 > 0.6, "{goal:?}");
                }
                Decision::GoTo(goal, Some(_)) => {
                    assert!(!reaches && (goal.0 - 0.25).abs() < 1e-9, "{goal:?}");
                }
                other => panic!("{other:?}"),
            }
        }
    }

    #[test]
    fn explores_a_frontier_then_goes_home_settles_then_completes() {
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
        // Arrived 0.03 m off by the estimate: it stops, settles, and drives again.
        assert_eq!(
            e.step(&map, &d, &at(9.0, 0.33, true, false), &astar, &cfg),
            Decision::Hold
        );
        assert_eq!(
            e.step(&map, &d, &at(9.5, 0.33, false, false), &astar, &cfg),
            Decision::Continue
        );
        assert_eq!(
            e.step(&map, &d, &at(10.0, 0.33, false, false), &astar, &cfg),
            Decision::GoTo((0.3, 0.5), Some(0.0))
        );
        // Then 0.01 m off: done after the settling time.
        assert_eq!(
            e.step(&map, &d, &at(12.0, 0.31, true, false), &astar, &cfg),
            Decision::Hold
        );
        assert_eq!(
            e.step(&map, &d, &at(13.0, 0.31, false, false), &astar, &cfg),
            Decision::Stop
        );
        assert_eq!(e.state, ExplorationState::Completed);
        assert!(e.given_up.is_empty());
    }

    #[test]
    fn a_reachable_frontier_that_keeps_failing_never_ends_completed() {
        let map = half_known_room();
        let d = ObstacleDistanceGrid::new(&map);
        let (astar, cfg) = (AstarConfig::default(), ExplorationConfig::default());
        let mut e = Explorer::new(Pose2::new(0.3, 0.5, 0.0));
        e.step(&map, &d, &progress(1.0, false, false), &astar, &cfg);
        // Each arrival leaves the frontier as it was: its approach points fail one at
        // a time, each new goal at least the exclusion radius from the failed ones.
        let mut goals = vec![e.target.unwrap().goal];
        for k in 0..cfg.attempts_per_frontier {
            let d2 = e.step(
                &map,
                &d,
                &progress(2.0 + f64::from(k), true, false),
                &astar,
                &cfg,
            );
            if k + 1 < cfg.attempts_per_frontier {
                let Decision::GoTo(g, None) = d2 else {
                    panic!("{d2:?}")
                };
                assert!(
                    goals
                        .iter()
                        .all(|o| (o.0 - g.0).hypot(o.1 - g.1) > cfg.frontier.blacklist_radius_m)
                );
                goals.push(g);
            } else {
                // Nothing left to try: first a turn round where it stands.
                let pi = std::f64::consts::PI;
                assert_eq!(d2, Decision::GoTo((0.3, 0.5), Some(pi)));
            }
        }
        assert_eq!(e.failed.len(), cfg.attempts_per_frontier as usize);
        assert_eq!(e.state, ExplorationState::Exploring);
        assert_eq!(
            e.step(&map, &d, &progress(6.0, false, false), &astar, &cfg),
            Decision::Continue
        );
        // Turned round and the frontier is still there: home.
        assert_eq!(
            e.step(&map, &d, &progress(8.0, true, false), &astar, &cfg),
            Decision::GoTo((0.3, 0.5), Some(0.0))
        );
        assert_eq!(e.state, ExplorationState::ReturningHome);
        assert!(e.step(&map, &d, &progress(9.0, true, false), &astar, &cfg) == Decision::Hold);
        assert_eq!(
            e.step(&map, &d, &progress(11.0, false, false), &astar, &cfg),
            Decision::Stop
        );
        assert_eq!(e.state, ExplorationState::FrontiersUnreachable);
        assert_eq!(e.given_up.len(), 1);
        assert!(e.given_up[0].reachable);
    }

    #[test]
    fn a_given_up_point_is_retried_when_the_map_near_it_changes() {
        let mut map = half_known_room();
        let d = ObstacleDistanceGrid::new(&map);
        let (astar, cfg) = (AstarConfig::default(), ExplorationConfig::default());
        let mut e = Explorer::new(Pose2::new(0.3, 0.5, 0.0));
        e.step(&map, &d, &progress(1.0, false, false), &astar, &cfg);
        e.step(&map, &d, &progress(2.0, true, false), &astar, &cfg);
        assert_eq!(e.failed.len(), 1);
        let failed = e.failed[0].goal;
        // A strip of unknown cells beside the failed point becomes known (free).
        let g = map.geometry;
        let c = g.cell_of(failed.0, failed.1);
        for y in 1..19 {
            for dx in 3..6 {
                map.set(Cell::new(c.x + dx, y), -100);
            }
        }
        let d = ObstacleDistanceGrid::new(&map);
        e.step(&map, &d, &progress(6.0, false, false), &astar, &cfg);
        assert!(e.failed.iter().all(|f| f.goal != failed), "{:?}", e.failed);
    }

    #[test]
    fn unreachable_home_fails() {
        let map = half_known_room();
        let d = ObstacleDistanceGrid::new(&map);
        let (astar, cfg) = (AstarConfig::default(), ExplorationConfig::default());
        let mut e = Explorer::new(Pose2::new(0.3, 0.5, 0.0));
        e.step(&map, &d, &progress(1.0, false, false), &astar, &cfg);
        let first = e.target.unwrap().goal;
        e.step(&map, &d, &progress(1.1, false, true), &astar, &cfg);
        assert_eq!(e.failed[0].goal, first);
        // Far from home and every plan home fails: Failed after the allowed attempts.
        e.state = ExplorationState::ReturningHome;
        let away = at(2.0, 0.8, false, true);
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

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

// The state machine's steps are split by what they do: `choose` picks the next frontier
// (or turns home), `return_home` drives home and judges the stop there. They are child
// modules so that they see the explorer's private fields; they import from here, never
// the reverse (only `mod` declarations point down).
mod choose;
mod return_home;

pub use super::config::ExplorationConfig;
pub use super::state::{
    Decision, ExplorationState, FailedGoal, HomeFailure, LeftFrontier, Progress,
};

use super::frontier::{Frontier, FrontierTarget};
use super::progress::StallWatch;
use crate::geometry::Pose2;
use crate::mapping::{Cell, OccupancyGrid};
use crate::planning::astar::{AstarConfig, NoPathReason};
use crate::planning::obstacle_distance::ObstacleDistanceGrid;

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
    /// Why the robot did not get home, when it did not.
    pub home_failure: Option<HomeFailure>,
    /// The reachable pose nearest home, driven to when home could not be reached.
    home_fallback: Option<(f64, f64)>,
    /// The last reason a plan home failed.
    last_home_failure: Option<NoPathReason>,
    /// Legs home that stalled.
    stalls_home: u32,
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

impl Explorer {
    /// True when the robot made no progress along its path for `stall_timeout_s`.
    fn stalled(&mut self, progress: &Progress, cfg: &ExplorationConfig) -> bool {
        self.watch.stalled(
            progress.time_s,
            progress.path,
            cfg.min_progress_m,
            cfg.min_turn_progress_rad,
            cfg.stall_timeout_s,
        )
    }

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
                let stalled = self.target.is_some() && self.stalled(progress, cfg);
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
            ExplorationState::ReturningHome => self.return_home(progress, distances, astar, cfg),
            ExplorationState::Completed
            | ExplorationState::FrontiersUnreachable
            | ExplorationState::Failed => Decision::Stop,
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
    fn a_frontier_behind_a_gap_too_narrow_is_left_saying_by_how_much() {
        // Arrange: a wall at x = 0.5 m with a 3-cell (0.15 m) gap: its middle cell keeps
        // 0.1 m from the jambs; the robot needs more than 0.15 m.
        let rows = room_rows(40, 20, |x, y| match x {
            10 if !(9..12).contains(&y) => '#',
            x if x < 20 => '.',
            _ => '?',
        });
        let map = grid_from_rows(&rows, (0.0, 0.0));
        let d = ObstacleDistanceGrid::new(&map);
        let cfg = ExplorationConfig::default();
        let astar = AstarConfig {
            robot_radius_m: 0.15,
            escape_radius_m: None,
            ..AstarConfig::default()
        };
        let mut e = Explorer::new(Pose2::new(0.25, 0.5, 0.0));
        // Act: the wait, the turn round, then the choice that turns home.
        e.step(&map, &d, &at(0.0, 0.25, false, false), &astar, &cfg);
        e.step(&map, &d, &at(1.0, 0.25, false, false), &astar, &cfg);
        e.step(&map, &d, &at(2.0, 0.25, true, false), &astar, &cfg);
        // Assert
        assert_eq!(e.state, ExplorationState::ReturningHome);
        let left = &e.given_up[0];
        assert!(!left.reachable);
        assert!((left.widest_m - 0.1).abs() < 1e-6, "{left:?}");
        assert!(
            left.why().starts_with("too narrow by 0.100 m"),
            "{}",
            left.why()
        );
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
        // Out of attempts: once more, to the reachable pose nearest home.
        let Decision::GoTo(p, _) = e.step(&map, &d, &away, &astar, &cfg) else {
            panic!("{:?}", e.state)
        };
        assert!((p.0 - 0.3).hypot(p.1 - 0.5) < 0.05, "{p:?}");
        // That fails too: Failed, saying why.
        assert_eq!(e.step(&map, &d, &away, &astar, &cfg), Decision::Stop);
        assert_eq!(e.state, ExplorationState::Failed);
        let why = e.home_failure.as_ref().unwrap().to_string();
        assert!(why.contains("attempts to drive home"), "{why}");
    }
}

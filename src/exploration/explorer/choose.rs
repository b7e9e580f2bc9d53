//! The explorer's choice of the next frontier: the cheapest reachable approach point of a
//! frontier not given up, at the planner's clearance and then at its escape clearance; a
//! turn round where the robot stands when none is left; then the list of frontiers left
//! and the turn home.

use super::{
    Decision, ExplorationConfig, ExplorationState, Explorer, LeftFrontier, Progress, known_near,
};
use crate::exploration::frontier::{Frontier, NoTarget, cheapest, find_frontiers, frontier_goals};
use crate::exploration::progress::StallWatch;
use crate::geometry::Pose2;
use crate::mapping::{Cell, OccupancyGrid};
use crate::planning::astar::AstarConfig;
use crate::planning::obstacle_distance::{ObstacleDistanceGrid, START_SEARCH_M};
use crate::planning::widest::widest_clearance;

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
    /// Picks the next frontier, or turns home when none is left to try.
    pub(super) fn choose(
        &mut self,
        map: &OccupancyGrid,
        distances: &ObstacleDistanceGrid,
        progress: &Progress,
        astar: &AstarConfig,
        cfg: &ExplorationConfig,
    ) -> Decision {
        self.last_check_s = progress.time_s;
        self.frontiers = find_frontiers(map, cfg.frontier.min_length_m);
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
        let widest = widest_clearance(distances, g.cell_of(robot.0, robot.1));
        let k = (cfg.frontier.reach_radius_m / g.meters_per_cell).floor() as i32;
        let widest_near = |f: &Frontier| {
            let near = f.cells.iter().flat_map(|c| {
                (-k..=k).flat_map(move |dy| (-k..=k).map(move |dx| Cell::new(c.x + dx, c.y + dy)))
            });
            near.filter_map(|c| g.index(c))
                .map(|i| widest[i])
                .fold(0.0f32, f32::max)
        };
        self.given_up = (self.frontiers.iter().zip(&reachable))
            .map(|(f, r)| LeftFrontier {
                centroid: f.centroid,
                cells: f.cells.len(),
                reachable: r.is_some(),
                widest_m: f64::from(widest_near(f)),
                needed_m: reach.robot_radius_m,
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
        self.watch = StallWatch::new(progress.time_s);
        Decision::GoTo((self.home.x, self.home.y), Some(self.home.theta))
    }
}

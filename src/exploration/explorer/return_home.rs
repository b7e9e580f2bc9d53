//! The explorer's last leg: drive home, stop and let the estimate settle, judge the stop,
//! and drive again while too far, within a number of attempts. A leg that stalls (no
//! progress along its path for `stall_timeout_s`) spends an attempt and plans again.
//! When the attempts are spent far from home, the robot drives once more, to the pose
//! nearest home that the planner reaches, and the run ends `Failed` with the reason
//! ([`HomeFailure`]).

use super::{Decision, ExplorationConfig, ExplorationState, Explorer, Progress};
use crate::exploration::progress::StallWatch;
use crate::exploration::state::HomeFailure;
use crate::planning::astar::{AstarConfig, AstarPlanner, NoPathReason};
use crate::planning::obstacle_distance::{ObstacleDistanceGrid, START_SEARCH_M};

/// The cell centre nearest `home` among those the planner reaches from `from` (at the
/// robot radius, else at the escape clearance); ties go to the lower cell index.
fn nearest_reachable(
    distances: &ObstacleDistanceGrid,
    from: (f64, f64),
    home: (f64, f64),
    astar: &AstarConfig,
) -> Option<(f64, f64)> {
    let g = *distances.geometry();
    let mut planner = AstarPlanner::new();
    for a in std::iter::once(*astar).chain(astar.escape()) {
        let start = distances
            .nearest_traversable(from, a.robot_radius_m, START_SEARCH_M)
            .map_or(from, |c| g.center_of(c));
        if !planner.explore_from(distances, start, &a) {
            continue;
        }
        let best = (0..g.len())
            .filter(|&i| planner.reached_cost(i).is_some())
            .map(|i| {
                let p = g.center_of(g.cell_at(i));
                ((p.0 - home.0).hypot(p.1 - home.1), i, p)
            })
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        if let Some((_, _, p)) = best {
            return Some(p);
        }
    }
    None
}

impl Explorer {
    /// Drives home, settles, and drives again until within the tolerance.
    pub(super) fn return_home(
        &mut self,
        progress: &Progress,
        distances: &ObstacleDistanceGrid,
        astar: &AstarConfig,
        cfg: &ExplorationConfig,
    ) -> Decision {
        let goal = self.home_fallback.unwrap_or((self.home.x, self.home.y));
        let go_home = Decision::GoTo(goal, Some(self.home.theta));
        // A blocked start is the robot's problem (a wall just mapped beside it), not
        // home's: the planner starts from the nearest clear cell, so plan again without
        // spending an attempt.
        if progress.plan_failure == Some(NoPathReason::StartBlocked) {
            return go_home;
        }
        if let Some(r) = progress.plan_failure {
            self.last_home_failure = Some(r);
        }
        let stalled = self.settled_from_s.is_none() && self.stalled(progress, cfg);
        if stalled {
            self.stalls_home += 1;
        }
        if progress.plan_failure.is_some()
            || stalled
            || (progress.arrived && self.settled_from_s.is_none())
        {
            if progress.arrived {
                self.settled_from_s = Some(progress.time_s);
                return Decision::Hold;
            }
            return self.home_again(go_home, progress, distances, astar, cfg);
        }
        if let Some(since) = self.settled_from_s
            && progress.time_s - since >= cfg.home_settle_s
        {
            self.settled_from_s = None;
            if progress.pose.distance(&self.home) <= cfg.home_tolerance_m {
                self.state = self.outcome.unwrap_or(ExplorationState::Completed);
                return Decision::Stop;
            }
            return self.home_again(go_home, progress, distances, astar, cfg);
        }
        Decision::Continue
    }

    fn home_again(
        &mut self,
        go_home: Decision,
        progress: &Progress,
        distances: &ObstacleDistanceGrid,
        astar: &AstarConfig,
        cfg: &ExplorationConfig,
    ) -> Decision {
        let pose = &progress.pose;
        self.watch = StallWatch::new(progress.time_s);
        if self.home_attempts < cfg.home_attempts {
            self.home_attempts += 1;
            return go_home;
        }
        // Out of attempts: at home all the same when near enough (the estimate
        // wanders by a centimetre or two at rest).
        let home = (self.home.x, self.home.y);
        if pose.distance(&self.home) <= cfg.home_close_enough_m {
            self.state = self.outcome.unwrap_or(ExplorationState::Completed);
            return Decision::Stop;
        }
        // Else, once, the reachable pose nearest home; then the run has failed.
        if self.home_fallback.is_none()
            && let Some(p) = nearest_reachable(distances, (pose.x, pose.y), home, astar)
            && (p.0 - pose.x).hypot(p.1 - pose.y) > cfg.home_close_enough_m
        {
            self.home_fallback = Some(p);
            return Decision::GoTo(p, Some(self.home.theta));
        }
        let nearest = self
            .home_fallback
            .map(|p| (p.0 - home.0).hypot(p.1 - home.1));
        self.home_failure = Some(match (self.last_home_failure, nearest) {
            (Some(reason), Some(nearest_m)) if nearest_m > cfg.home_close_enough_m => {
                HomeFailure::Unreachable {
                    reason: reason.to_string(),
                    nearest_m,
                }
            }
            _ => HomeFailure::AttemptsSpent {
                attempts: self.home_attempts,
                stalls: self.stalls_home,
                distance_m: pose.distance(&self.home),
            },
        });
        self.state = ExplorationState::Failed;
        Decision::Stop
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{grid_from_rows, room_rows};

    #[test]
    fn the_nearest_reachable_pose_to_a_walled_off_home() {
        // A 2 m x 1 m room cut by a full wall at x = 1 m: home on the far side.
        let rows = room_rows(40, 20, |x, _| if x == 20 { '#' } else { '.' });
        let map = grid_from_rows(&rows, (0.0, 0.0));
        let d = ObstacleDistanceGrid::new(&map);
        let astar = AstarConfig::default();
        let p = nearest_reachable(&d, (0.3, 0.5), (1.5, 0.5), &astar).unwrap();
        // The nearest cell keeping more than the radius from the wall at 1.0-1.05 m.
        assert!(p.0 < 1.0 - astar.robot_radius_m && p.0 > 0.8, "{p:?}");
        assert!((p.1 - 0.5).abs() < 0.05, "{p:?}");
    }
}

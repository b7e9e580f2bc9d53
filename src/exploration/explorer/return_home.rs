//! The explorer's last leg: drive home, stop and let the estimate settle, judge the stop,
//! and drive again while too far, within a number of attempts.

use super::{Decision, ExplorationConfig, ExplorationState, Explorer, Progress};
use crate::geometry::Pose2;
use crate::planning::astar::NoPathReason;

impl Explorer {
    /// Drives home, settles, and drives again until within the tolerance.
    pub(super) fn return_home(&mut self, progress: &Progress, cfg: &ExplorationConfig) -> Decision {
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
}

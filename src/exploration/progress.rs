//! Is the robot getting anywhere? The stall test of the explorer, without ECS.
//!
//! Progress toward a goal is measured on the path being followed, not on the straight
//! line to the goal (a path may lead away first): `left = |p - w_i| + Σ_{j>i} |w_j -
//! w_{j-1}|`, the distance still to drive from the pose `p` through the current
//! waypoint `w_i` and the rest. The controller turns in place before it drives
//! (at 0.1 rad/s a turn-around takes 31 s), so the turn still to do, `turn = |wrap(θ* -
//! θ)|` (θ* the bearing of `w_i`, or its final heading once there), counts as well.
//! A tick makes progress when the plan's waypoint index advanced, or `left` fell
//! `min_progress_m` below its lowest so far, or `turn` fell `min_turn_progress_rad`
//! below its lowest since the last such step; a goal stalls when no tick made progress
//! for `stall_timeout_s`. A new plan restarts the lowest values but not the clock, so
//! replanning over and over without moving still stalls.

use crate::control::Waypoint;
use crate::geometry::{Pose2, wrap_angle};

/// The robot's place on its current plan, as the explorer sees it each tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathProgress {
    /// Which plan this is (a count of plans made; a new value is a new plan).
    pub plan: u64,
    /// Index of the waypoint being driven to.
    pub index: usize,
    /// Distance still to drive along the plan, m.
    pub left_m: f64,
    /// Turn still to do toward the current waypoint (or its final heading), rad.
    pub turn_rad: f64,
}

/// `left` and `turn` of the file header, for `pose` on the waypoints `path` at `index`; `at_heading` says the controller is at the
/// waypoint and turning to its heading. `None` when the index is past the end.
pub fn path_progress(
    plan: u64,
    pose: &Pose2,
    path: &[Waypoint],
    index: usize,
    at_heading: bool,
) -> Option<PathProgress> {
    let &Waypoint { x, y, theta } = path.get(index)?;
    let rest: f64 = path[index..]
        .windows(2)
        .map(|w| (w[1].x - w[0].x).hypot(w[1].y - w[0].y))
        .sum();
    let want = match (at_heading, theta) {
        (true, Some(th)) => th,
        (true, None) => pose.theta,
        (false, _) => (y - pose.y).atan2(x - pose.x),
    };
    Some(PathProgress {
        plan,
        index,
        left_m: (x - pose.x).hypot(y - pose.y) + rest,
        turn_rad: wrap_angle(want - pose.theta).abs(),
    })
}

/// The stall test's memory for one goal.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StallWatch {
    last: Option<PathProgress>,
    lowest_left_m: f64,
    lowest_turn_rad: f64,
    progressed_s: f64,
}

impl StallWatch {
    /// A watch started at `time_s` (a new goal).
    pub fn new(time_s: f64) -> Self {
        Self {
            progressed_s: time_s,
            ..Default::default()
        }
    }

    /// Takes this tick's place on the plan (none: no plan yet); true when the goal has
    /// stalled (no progress for `timeout_s`).
    pub fn stalled(
        &mut self,
        time_s: f64,
        now: Option<PathProgress>,
        min_progress_m: f64,
        min_turn_progress_rad: f64,
        timeout_s: f64,
    ) -> bool {
        if let Some(p) = now {
            match self.last {
                Some(l) if l.plan == p.plan => {
                    let advanced = p.index > l.index;
                    let nearer = p.left_m < self.lowest_left_m - min_progress_m;
                    let turned = p.turn_rad < self.lowest_turn_rad - min_turn_progress_rad;
                    if advanced || nearer || turned {
                        self.progressed_s = time_s;
                        self.lowest_left_m = self.lowest_left_m.min(p.left_m);
                        self.lowest_turn_rad = p.turn_rad;
                    }
                }
                // A new plan: its own lowest values, the same clock.
                _ => (self.lowest_left_m, self.lowest_turn_rad) = (p.left_m, p.turn_rad),
            }
            self.last = Some(p);
        }
        time_s - self.progressed_s > timeout_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const fn wp(x: f64, y: f64, theta: Option<f64>) -> Waypoint {
        Waypoint { x, y, theta }
    }

    const PATH: [Waypoint; 3] = [
        wp(1.0, 0.0, None),
        wp(1.0, 1.0, None),
        wp(2.0, 1.0, Some(0.0)),
    ];

    #[test]
    fn left_is_measured_along_the_path_and_turn_toward_the_waypoint() {
        let p = path_progress(
            1,
            &Pose2::new(0.0, 0.0, std::f64::consts::PI),
            &PATH,
            0,
            false,
        )
        .unwrap();
        assert!((p.left_m - 3.0).abs() < 1e-12);
        assert!((p.turn_rad - std::f64::consts::PI).abs() < 1e-12);
        let at = path_progress(1, &Pose2::new(2.0, 1.0, 0.5), &PATH, 2, true).unwrap();
        assert!(at.left_m.abs() < 1e-12 && (at.turn_rad - 0.5).abs() < 1e-12);
        assert!(path_progress(1, &Pose2::default(), &PATH, 3, false).is_none());
    }

    #[test]
    fn a_long_turn_in_place_is_progress_standing_still_is_not() {
        let mut w = StallWatch::new(0.0);
        let at =
            |_t: f64, theta: f64| path_progress(1, &Pose2::new(0.0, 0.0, theta), &PATH, 0, false);
        // Turning around at 0.1 rad/s from facing away: 31 s without coming nearer.
        let mut t = 0.0;
        while t < 31.0 {
            assert!(
                !w.stalled(t, at(t, std::f64::consts::PI - 0.1 * t), 0.05, 0.1, 30.0),
                "{t}"
            );
            t += 0.1;
        }
        // Then stuck facing the waypoint: stalls 30 s later, not before.
        assert!(!w.stalled(55.0, at(55.0, 0.0), 0.05, 0.1, 30.0));
        assert!(w.stalled(61.5, at(61.5, 0.0), 0.05, 0.1, 30.0));
    }

    #[test]
    fn replanning_without_moving_still_stalls() {
        let mut w = StallWatch::new(0.0);
        for k in 0..40u64 {
            let p = path_progress(k, &Pose2::default(), &PATH, 0, false);
            let stalled = w.stalled(k as f64, p, 0.05, 0.1, 30.0);
            assert_eq!(stalled, k > 30, "{k}");
        }
        // Driving along the path is progress, 5 cm at a time.
        let mut w = StallWatch::new(0.0);
        for k in 0..400 {
            let x = 0.0025 * f64::from(k);
            let p = path_progress(7, &Pose2::new(x, 0.0, 0.0), &PATH, 0, false);
            assert!(!w.stalled(f64::from(k) * 0.1, p, 0.05, 0.1, 30.0));
        }
    }
}

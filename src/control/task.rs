//! The tasks of the course's challenges, as waypoints for the mission: the Looper's
//! laps of a square, a list of waypoints, or the Dungeon Explorer (frontier
//! exploration, then home; no waypoints up front).

use serde::{Deserialize, Serialize};

use super::rtr::Waypoint;
use crate::geometry::Pose2;

/// The most laps a Looper task may ask for (4 waypoints each, made when the run starts).
pub const MAX_LOOPER_LAPS: u32 = 10_000;

/// What the robot does.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Task {
    /// Drive through these waypoints in order.
    Waypoints(Vec<Waypoint>),
    /// The Looper challenge: `laps` counter-clockwise laps of a square of side `side_m`
    /// whose first corner is the start pose and first side lies along its heading.
    Looper {
        /// Number of laps, 1 to [`MAX_LOOPER_LAPS`].
        laps: u32,
        /// Side of the square, m.
        side_m: f64,
    },
    /// The Dungeon Explorer challenge: SLAM and frontier exploration of an unknown
    /// world, then back to the start pose.
    Explore,
}

impl Task {
    /// The waypoints of the task from `start`.
    pub fn waypoints(&self, start: &Pose2) -> Vec<Waypoint> {
        match self {
            Task::Explore => Vec::new(),
            Task::Waypoints(w) => w.clone(),
            Task::Looper { laps, side_m } => {
                let s = *side_m;
                let corners = [(s, 0.0), (s, s), (0.0, s), (0.0, 0.0)];
                let mut out = Vec::new();
                for _ in 0..*laps {
                    for &(x, y) in &corners {
                        let p = start.compose(&Pose2::new(x, y, 0.0));
                        out.push(Waypoint {
                            x: p.x,
                            y: p.y,
                            theta: None,
                        });
                    }
                }
                if let Some(last) = out.last_mut() {
                    last.theta = Some(start.theta);
                }
                out
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn looper_square_follows_the_start_heading() {
        let start = Pose2::new(1.0, 2.0, std::f64::consts::FRAC_PI_2);
        let w = Task::Looper {
            laps: 2,
            side_m: 1.0,
        }
        .waypoints(&start);
        assert_eq!(w.len(), 8);
        assert!((w[0].x - 1.0).abs() < 1e-12 && (w[0].y - 3.0).abs() < 1e-12);
        assert!((w[1].x - 0.0).abs() < 1e-12 && (w[1].y - 3.0).abs() < 1e-12);
        assert_eq!(w[7].theta, Some(std::f64::consts::FRAC_PI_2));
    }
}

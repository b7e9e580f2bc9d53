//! Which scans are inserted into the map: all of them while the robot stands still
//! (each confirms the same cells at the same pose), and while it moves only once it
//! has travelled `min_travel_m` or turned `min_turn_rad` since the last inserted scan.
//!
//! Inserted at every scan while turning, the map follows the estimate: each scan's
//! small lag behind the turn is written into the cells the next scan is matched to,
//! and the errors add up. Spacing the insertions lets the filter settle on the map
//! between them.

use serde::{Deserialize, Serialize};

use crate::geometry::{Pose2, wrap_angle};

/// The gate's thresholds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UpdateGate {
    /// Travel since the last inserted scan that lets the next one in, m. Default 0.1.
    pub min_travel_m: f64,
    /// Turn since the last inserted scan that lets the next one in, rad. Default 0.2.
    pub min_turn_rad: f64,
    /// Odometry that moved less than this (m, and rad of turn) since the previous scan
    /// counts as standing still. Default 1e-4.
    pub still_threshold: f64,
}

impl Default for UpdateGate {
    fn default() -> Self {
        Self {
            min_travel_m: 0.1,
            min_turn_rad: 0.2,
            still_threshold: 1e-4,
        }
    }
}

impl UpdateGate {
    /// Checks the values; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("min_travel_m", self.min_travel_m),
            ("min_turn_rad", self.min_turn_rad),
            ("still_threshold", self.still_threshold),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} = {v}: expected a finite value >= 0"));
            }
        }
        Ok(())
    }

    /// True when a scan at `pose` goes into the map: `last` is the pose of the last
    /// inserted scan (none yet: true), `odometry` and `previous_odometry` the odometry
    /// at this scan and at the one before.
    pub fn admits(
        &self,
        pose: Pose2,
        last: Option<Pose2>,
        odometry: Option<Pose2>,
        previous_odometry: Option<Pose2>,
    ) -> bool {
        let Some(last) = last else { return true };
        let still = match (odometry, previous_odometry) {
            (Some(a), Some(b)) => {
                a.distance(&b) < self.still_threshold
                    && wrap_angle(a.theta - b.theta).abs() < self.still_threshold
            }
            _ => false,
        };
        still
            || pose.distance(&last) >= self.min_travel_m
            || wrap_angle(pose.theta - last.theta).abs() >= self.min_turn_rad
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scans_go_in_when_still_or_far_enough_from_the_last() {
        let g = UpdateGate::default();
        let p = |x, th| Pose2::new(x, 0.0, th);
        let o = Some(p(0.0, 0.0));
        assert!(g.admits(p(0.0, 0.0), None, None, None));
        // Standing still: every scan.
        assert!(g.admits(p(0.0, 0.0), Some(p(0.0, 0.0)), o, o));
        // Turning: only past 0.2 rad; driving: past 0.1 m.
        let moving = Some(p(0.0, 0.05));
        assert!(!g.admits(p(0.0, 0.1), Some(p(0.0, 0.0)), moving, o));
        assert!(g.admits(p(0.0, 0.21), Some(p(0.0, 0.0)), moving, o));
        assert!(g.admits(p(0.0, -0.21), Some(p(0.0, 0.0)), moving, o));
        assert!(!g.admits(p(0.09, 0.0), Some(p(0.0, 0.0)), moving, o));
        assert!(g.admits(p(0.11, 0.0), Some(p(0.0, 0.0)), moving, o));
        assert!(
            UpdateGate {
                min_turn_rad: -1.0,
                ..g
            }
            .validate()
            .is_err()
        );
    }
}

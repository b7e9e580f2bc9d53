//! Dead reckoning from the board's raw encoder counts, for boards whose MBOT_ODOMETRY
//! is not wanted: each wheel rolled `polarity · Δticks · 2π·r / counts_per_rev` metres,
//! and the pose moves along the arc of [`wheel_travel_delta`].
//!
//! Raw `ticks` are not polarity-corrected by the firmware (the Classic's right motor is
//! mirrored, so forward reads left > 0, right < 0): the polarities are configuration.
//! Differences of the cumulative `ticks` are used, not `delta_ticks`, so a dropped
//! packet loses no motion.

use serde::{Deserialize, Serialize};

use crate::geometry::Pose2;
use crate::sim::diff_drive::{WheelTravel, wheel_travel_delta};

/// How the encoders count.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EncoderConfig {
    /// +1 or −1: sign that makes the left wheel (slot 0) count up rolling forward.
    /// Default +1.
    pub left_polarity: i8,
    /// +1 or −1 for the right wheel (slot 1). Default −1 (mirrored motor).
    pub right_polarity: i8,
    /// Counts per wheel revolution (encoder resolution × gear ratio). Default 3744
    /// (48 × 78, the MBot Classic).
    pub counts_per_wheel_rev: f64,
}

impl Default for EncoderConfig {
    fn default() -> Self {
        Self {
            left_polarity: 1,
            right_polarity: -1,
            counts_per_wheel_rev: 3744.0,
        }
    }
}

impl EncoderConfig {
    /// Checks the values; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        for (name, p) in [
            ("left_polarity", self.left_polarity),
            ("right_polarity", self.right_polarity),
        ] {
            if p != 1 && p != -1 {
                return Err(format!("{name} must be 1 or -1 (got {p})"));
            }
        }
        crate::core::config_file::require_positive(&[(
            "counts_per_wheel_rev",
            self.counts_per_wheel_rev,
        )])
    }
}

/// Integrates encoder counts into a pose.
#[derive(Clone, Debug)]
pub struct EncoderOdometry {
    cfg: EncoderConfig,
    wheel_radius_m: f64,
    base_radius_m: f64,
    last: Option<[i64; 2]>,
    pose: Pose2,
}

impl EncoderOdometry {
    /// Odometry starting at the origin.
    pub fn new(cfg: EncoderConfig, wheel_radius_m: f64, base_radius_m: f64) -> Self {
        Self {
            cfg,
            wheel_radius_m,
            base_radius_m,
            last: None,
            pose: Pose2::default(),
        }
    }

    /// Takes the cumulative counts of slots 0 (left) and 1 (right); returns the pose.
    /// The first call only sets the reference.
    pub fn update(&mut self, ticks: [i64; 2]) -> Pose2 {
        if let Some(last) = self.last {
            let per_count =
                std::f64::consts::TAU * self.wheel_radius_m / self.cfg.counts_per_wheel_rev;
            let roll =
                |i: usize, p: i8| f64::from(p) * ticks[i].wrapping_sub(last[i]) as f64 * per_count;
            let travel = WheelTravel {
                left_m: roll(0, self.cfg.left_polarity),
                right_m: roll(1, self.cfg.right_polarity),
            };
            self.pose = self
                .pose
                .compose(&wheel_travel_delta(&travel, self.base_radius_m));
        }
        self.last = Some(ticks);
        self.pose
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forward_and_turn_with_the_mirrored_right_motor() {
        let cfg = EncoderConfig::default();
        assert!(cfg.validate().is_ok());
        let mut o = EncoderOdometry::new(cfg, 0.0418, 0.0779);
        o.update([100, -100]);
        // One wheel revolution forward: left +3744, right -3744 raw.
        let p = o.update([100 + 3744, -100 - 3744]);
        let rev = std::f64::consts::TAU * 0.0418;
        assert!((p.x - rev).abs() < 1e-9 && p.y.abs() < 1e-12 && p.theta.abs() < 1e-12);
        // Turning in place CCW: left rolls back (raw down), right forward (raw down too).
        let q = o.update([100 + 3744 - 374, -100 - 3744 - 374]);
        assert!(q.theta > 0.0 && (q.x - rev).abs() < 1e-9);
        let bad = EncoderConfig {
            right_polarity: 0,
            ..cfg
        };
        assert_eq!(
            bad.validate().unwrap_err(),
            "right_polarity must be 1 or -1 (got 0)"
        );
    }
}

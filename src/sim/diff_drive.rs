//! Kinematics of the MBot Classic's differential drive: velocity command to wheel
//! speeds, and wheel travel to an exact constant-curvature arc.
//!
//! Inverse kinematics (wheels positive forward, `B` the base radius = half the wheel
//! separation, `r` the wheel radius): `ω_L = (v − B·w) / r`, `ω_R = (v + B·w) / r`.
//! (The firmware's right motor is mirrored; here both wheels count forward as positive.)
//!
//! Forward kinematics over one step where the wheels roll `d_L` and `d_R` metres at
//! constant speeds: the robot follows an arc of length `ds = (d_L + d_R) / 2` while
//! turning by `dθ = (d_R − d_L) / (2B)`. In the start frame the arc ends at the chord
//! `c = ds · sin(dθ/2) / (dθ/2)` along the direction `dθ/2`:
//! `Δ = (c·cos(dθ/2), c·sin(dθ/2), dθ)`, and the new pose is `pose ⊕ Δ`. This is exact
//! for any `dθ` (no Euler error), and the `sinc` form has no special case at `dθ = 0`.
//! See Siegwart, Nourbakhsh & Scaramuzza, "Introduction to Autonomous Mobile Robots",
//! section 5.2.4 (odometry of a differential drive).

use serde::{Deserialize, Serialize};

use crate::geometry::Pose2;
use crate::sensor::VelocityCommand;

/// The MBot Classic's geometry and speed limits.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotConfig {
    /// Wheel radius in metres. Default 0.0418 (firmware `mbot_classic_config.h`: 0.04185).
    /// Scales wheel angular speed to ground speed.
    pub wheel_radius_m: f64,
    /// Half the wheel separation, metres. Default 0.0779 (firmware 0.07786, track
    /// 0.156 m). Sets how far each wheel rolls per radian turned.
    pub base_radius_m: f64,
    /// Radius of the disc that must not touch a wall, metres. Default 0.1 (the course's
    /// planning radius; nav2 uses 0.09).
    pub robot_radius_m: f64,
    /// Largest forward or backward speed, m/s; also the top ground speed of either wheel.
    /// Default 0.5 (upper end of the 0.25-0.5 of the MBot configs; the course
    /// controllers drive at 0.2-0.3).
    pub max_linear_mps: f64,
    /// Largest turn rate, rad/s. Default 2.5 (upper end of the 1.5-2.5 of the MBot
    /// configs).
    pub max_angular_radps: f64,
}

impl Default for RobotConfig {
    fn default() -> Self {
        Self {
            wheel_radius_m: 0.0418,
            base_radius_m: 0.0779,
            robot_radius_m: 0.1,
            max_linear_mps: 0.5,
            max_angular_radps: 2.5,
        }
    }
}

/// Wheel angular speeds after the gearbox, rad/s, positive rolling forward.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WheelSpeeds {
    /// Left wheel, rad/s.
    pub left_radps: f64,
    /// Right wheel, rad/s.
    pub right_radps: f64,
}

/// Distance each wheel's rim rolled over the ground, metres, positive forward.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WheelTravel {
    /// Left wheel, metres.
    pub left_m: f64,
    /// Right wheel, metres.
    pub right_m: f64,
}

impl RobotConfig {
    /// Checks the values; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        crate::core::config_file::require_positive(&[
            ("wheel_radius_m", self.wheel_radius_m),
            ("base_radius_m", self.base_radius_m),
            ("robot_radius_m", self.robot_radius_m),
            ("max_linear_mps", self.max_linear_mps),
            ("max_angular_radps", self.max_angular_radps),
        ])
    }

    /// Top wheel speed, rad/s: the speed that rolls the rim at `max_linear_mps`.
    #[inline]
    pub fn max_wheel_speed_radps(&self) -> f64 {
        self.max_linear_mps / self.wheel_radius_m
    }

    /// Wheel speeds for a command: `v` and `w` are clamped to their limits (a
    /// non-finite value counts as 0), then, if a wheel would still exceed
    /// [`RobotConfig::max_wheel_speed_radps`], both wheels are scaled down by the same
    /// factor. Scaling both keeps the commanded curvature, so a saturated turn follows
    /// the arc the controller asked for, only slower.
    pub fn wheel_speeds(&self, cmd: &VelocityCommand) -> WheelSpeeds {
        let finite_or_zero = |x: f64| if x.is_finite() { x } else { 0.0 };
        let v = finite_or_zero(cmd.linear_mps).clamp(-self.max_linear_mps, self.max_linear_mps);
        let w = finite_or_zero(cmd.angular_radps)
            .clamp(-self.max_angular_radps, self.max_angular_radps);
        let left = (v - self.base_radius_m * w) / self.wheel_radius_m;
        let right = (v + self.base_radius_m * w) / self.wheel_radius_m;
        let peak = left.abs().max(right.abs());
        let limit = self.max_wheel_speed_radps();
        let s = if peak > limit { limit / peak } else { 1.0 };
        WheelSpeeds {
            left_radps: left * s,
            right_radps: right * s,
        }
    }

    /// Rim travel of each wheel turning at `speeds` for `dt_s` seconds.
    #[inline]
    pub fn travel(&self, speeds: &WheelSpeeds, dt_s: f64) -> WheelTravel {
        WheelTravel {
            left_m: speeds.left_radps * self.wheel_radius_m * dt_s,
            right_m: speeds.right_radps * self.wheel_radius_m * dt_s,
        }
    }
}

/// `sin(h) / h`, with its Taylor series near 0 (exact to double precision there).
#[inline]
fn sinc(h: f64) -> f64 {
    if h.abs() < 1e-4 {
        1.0 - h * h / 6.0
    } else {
        h.sin() / h
    }
}

/// The body-frame motion along an arc of length `distance_m` turning by `dtheta_rad`
/// (straight when `dtheta_rad` = 0, in place when `distance_m` = 0): compose it onto
/// the start pose with [`Pose2::compose`].
#[inline]
pub fn arc_delta(distance_m: f64, dtheta_rad: f64) -> Pose2 {
    let half = 0.5 * dtheta_rad;
    let chord = distance_m * sinc(half);
    let (s, c) = half.sin_cos();
    Pose2::new(chord * c, chord * s, dtheta_rad)
}

/// The body-frame motion of a differential drive of base radius `base_radius_m` whose
/// wheels rolled `travel` at constant speeds.
#[inline]
pub fn wheel_travel_delta(travel: &WheelTravel, base_radius_m: f64) -> Pose2 {
    arc_delta(
        0.5 * (travel.left_m + travel.right_m),
        (travel.right_m - travel.left_m) / (2.0 * base_radius_m),
    )
}

#[cfg(test)]
mod tests {
    use std::f64::consts::{FRAC_PI_2, PI};

    use super::*;

    fn cmd(v: f64, w: f64) -> VelocityCommand {
        VelocityCommand {
            linear_mps: v,
            angular_radps: w,
        }
    }

    #[test]
    fn wheel_speeds_follow_the_inverse_kinematics() {
        let c = RobotConfig::default();
        let s = c.wheel_speeds(&cmd(0.2, 1.0));
        assert!((s.left_radps - (0.2 - 0.0779) / 0.0418).abs() < 1e-12);
        assert!((s.right_radps - (0.2 + 0.0779) / 0.0418).abs() < 1e-12);
        // Back to body velocity: v = r (ωL + ωR) / 2, w = r (ωR − ωL) / 2B.
        let t = c.travel(&s, 1.0);
        assert!((0.5 * (t.left_m + t.right_m) - 0.2).abs() < 1e-12);
        assert!(((t.right_m - t.left_m) / (2.0 * 0.0779) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn commands_are_clamped_keeping_curvature() {
        let c = RobotConfig::default();
        // 2 m/s straight is clamped to 0.5 m/s: 0.5 / 0.0418 rad/s per wheel.
        let s = c.wheel_speeds(&cmd(2.0, 0.0));
        assert!((s.left_radps - 0.5 / 0.0418).abs() < 1e-12 && s.left_radps == s.right_radps);
        // 0.5 m/s at 2.5 rad/s: the right rim would roll 0.5 + 0.19475 m/s, so both are
        // scaled by 0.5 / 0.69475; the ratio v / w (the radius, 0.2 m) is unchanged.
        let s = c.wheel_speeds(&cmd(0.5, 2.5));
        assert!((s.right_radps - c.max_wheel_speed_radps()).abs() < 1e-12);
        let t = c.travel(&s, 1.0);
        let (v, w) = (
            0.5 * (t.left_m + t.right_m),
            (t.right_m - t.left_m) / (2.0 * 0.0779),
        );
        assert!((v / w - 0.2).abs() < 1e-12);
        assert!((v - 0.5 * 0.5 / 0.69475).abs() < 1e-12);
        assert_eq!(
            c.wheel_speeds(&cmd(f64::NAN, f64::INFINITY)),
            WheelSpeeds::default()
        );
    }

    #[test]
    fn pure_rotation_leaves_position_unchanged() {
        let p = Pose2::new(1.0, -2.0, 0.3);
        let b = 0.0779;
        let q = p.compose(&wheel_travel_delta(
            &WheelTravel {
                left_m: -b * FRAC_PI_2,
                right_m: b * FRAC_PI_2,
            },
            b,
        ));
        assert_eq!((q.x, q.y), (p.x, p.y));
        assert!((q.theta - (0.3 + FRAC_PI_2)).abs() < 1e-12);
    }

    #[test]
    fn straight_line_moves_v_dt_along_the_heading() {
        let p = Pose2::new(0.5, 0.5, PI / 6.0);
        let q = p.compose(&wheel_travel_delta(
            &WheelTravel {
                left_m: 0.3,
                right_m: 0.3,
            },
            0.0779,
        ));
        assert!((q.x - (0.5 + 0.3 * (PI / 6.0).cos())).abs() < 1e-12);
        assert!((q.y - (0.5 + 0.15)).abs() < 1e-12);
        assert_eq!(q.theta, PI / 6.0);
    }

    #[test]
    fn constant_curvature_ends_on_the_circle() {
        // A quarter circle of radius 0.5 m in one step and in 1000 steps: both end at
        // (0.5, 0.5, π/2), and every intermediate pose is 0.5 m from the centre (0, 0.5).
        let one = Pose2::default().compose(&arc_delta(0.5 * FRAC_PI_2, FRAC_PI_2));
        assert!((one.x - 0.5).abs() < 1e-12 && (one.y - 0.5).abs() < 1e-12);
        let mut p = Pose2::default();
        for _ in 0..1000 {
            p = p.compose(&arc_delta(0.5 * FRAC_PI_2 / 1000.0, FRAC_PI_2 / 1000.0));
            assert!((p.x.hypot(p.y - 0.5) - 0.5).abs() < 1e-12);
        }
        assert!((p.x - 0.5).abs() < 1e-12 && (p.y - 0.5).abs() < 1e-12);
        assert!((p.theta - FRAC_PI_2).abs() < 1e-12);
        // Tiny turns go through the Taylor branch and agree with the closed form.
        let a = arc_delta(1.0, 2e-4);
        let b = arc_delta(1.0, 1.9999e-4);
        assert!((a.y - 1e-4).abs() < 1e-12 && (a.y - b.y).abs() < 1e-8);
    }

    #[test]
    fn validate_names_the_field() {
        let c = RobotConfig {
            base_radius_m: 0.0,
            ..Default::default()
        };
        assert!(c.validate().unwrap_err().starts_with("base_radius_m"));
        assert!(RobotConfig::default().validate().is_ok());
    }
}

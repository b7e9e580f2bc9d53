//! The rotate-translate-rotate (RTR) waypoint controller (the course report's
//! Table I controller).
//!
//! For a target `(x*, y*, θ*)` and a pose `(x, y, θ)`, with `ρ = |(x*, y*) - (x, y)|` and
//! `α = wrap(atan2(y* - y, x* - x) - θ)`:
//! 1. *rotate to face*: `v = 0`, `ω = sat(K_r α)` until `|α| < ε_face`;
//! 2. *translate*: `v = sat(K_t ρ)`, `ω = sat(K_r α)` (heading correction) until `ρ < ε_pos`
//!    (back to 1 if `|α|` grows past `α_max`, and finished early once the target is behind);
//! 3. *rotate to heading* (when `θ*` is given): `ω = sat(K_r wrap(θ* - θ))` until `< ε_θ`.
//!
//! `sat` clamps to the configured maxima (0.1 by default, as in the report).

use serde::{Deserialize, Serialize};

use crate::geometry::{Pose2, wrap_angle};
use crate::sensor::VelocityCommand;

/// Gains, limits and tolerances of the RTR controller.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RtrConfig {
    /// Translational gain `K_t`, 1/s. Default 1 (report Table I).
    pub kt: f64,
    /// Rotational gain `K_r`, 1/s. Default 1.5 (report Table I).
    pub kr: f64,
    /// Saturation of the linear command, m/s. Default 0.1 (report Table I).
    pub max_linear_mps: f64,
    /// Saturation of the angular command, rad/s. Default 0.1 (report Table I).
    pub max_angular_radps: f64,
    /// A waypoint is reached within this distance, m. Default 0.02.
    pub position_tolerance_m: f64,
    /// Facing is done within this heading error, rad. Default 0.03.
    pub face_tolerance_rad: f64,
    /// A final heading is reached within this error, rad. Default 0.03.
    pub heading_tolerance_rad: f64,
    /// While translating, a heading error beyond this sends the controller back to
    /// rotating in place, rad. Default 0.6.
    pub max_drive_heading_error_rad: f64,
    /// Turn rate while the pose estimate is not valid (global localization, lost),
    /// rad/s: the robot turns in place, which its disc can always do without touching
    /// anything, and never drives blind. 0 stands still. Default 0.1 (the saturation).
    pub search_turn_radps: f64,
}

impl Default for RtrConfig {
    fn default() -> Self {
        Self {
            kt: 1.0,
            kr: 1.5,
            max_linear_mps: 0.1,
            max_angular_radps: 0.1,
            position_tolerance_m: 0.02,
            face_tolerance_rad: 0.03,
            heading_tolerance_rad: 0.03,
            max_drive_heading_error_rad: 0.6,
            search_turn_radps: 0.1,
        }
    }
}

impl RtrConfig {
    /// Checks every value is finite and positive; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        crate::core::config_file::require_positive(&[
            ("kt", self.kt),
            ("kr", self.kr),
            ("max_linear_mps", self.max_linear_mps),
            ("max_angular_radps", self.max_angular_radps),
            ("position_tolerance_m", self.position_tolerance_m),
            ("face_tolerance_rad", self.face_tolerance_rad),
            ("heading_tolerance_rad", self.heading_tolerance_rad),
            (
                "max_drive_heading_error_rad",
                self.max_drive_heading_error_rad,
            ),
        ])?;
        crate::core::config_file::require_non_negative(&[(
            "search_turn_radps",
            self.search_turn_radps,
        )])
    }
}

/// A target of the controller: a position and, optionally, a heading to end with.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Waypoint {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading to turn to on arrival, rad (none: keep the arrival heading).
    #[serde(default)]
    pub theta: Option<f64>,
}

/// The controller's phase for the current waypoint.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum RtrPhase {
    /// Turning in place to face the waypoint.
    #[default]
    RotateToFace,
    /// Driving to it with heading correction.
    Translate,
    /// Turning in place to its heading.
    RotateToHeading,
    /// At the waypoint.
    Done,
}

/// The RTR controller's state for one waypoint at a time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RtrController {
    /// Current phase.
    pub phase: RtrPhase,
}

impl RtrController {
    /// Starts over on a new waypoint.
    pub fn reset(&mut self) {
        self.phase = RtrPhase::RotateToFace;
    }

    /// The command that drives `pose` toward `target`; updates the phase. Returns a zero
    /// command once the phase is [`RtrPhase::Done`].
    pub fn command(&mut self, pose: &Pose2, target: &Waypoint, cfg: &RtrConfig) -> VelocityCommand {
        let sat = |v: f64, max: f64| v.clamp(-max, max);
        // Phases can finish within one call (a target already reached), so loop.
        for _ in 0..4 {
            let (dx, dy) = (target.x - pose.x, target.y - pose.y);
            let rho = dx.hypot(dy);
            let alpha = wrap_angle(dy.atan2(dx) - pose.theta);
            match self.phase {
                RtrPhase::RotateToFace => {
                    if rho < cfg.position_tolerance_m {
                        self.phase = RtrPhase::RotateToHeading;
                    } else if alpha.abs() < cfg.face_tolerance_rad {
                        self.phase = RtrPhase::Translate;
                    } else {
                        return VelocityCommand {
                            linear_mps: 0.0,
                            angular_radps: sat(cfg.kr * alpha, cfg.max_angular_radps),
                        };
                    }
                }
                RtrPhase::Translate => {
                    // Behind us (overshoot) counts as arrived once within twice the tolerance.
                    let behind = alpha.abs() > std::f64::consts::FRAC_PI_2
                        && rho < 2.0 * cfg.position_tolerance_m;
                    if rho < cfg.position_tolerance_m || behind {
                        self.phase = RtrPhase::RotateToHeading;
                    } else if alpha.abs() > cfg.max_drive_heading_error_rad {
                        self.phase = RtrPhase::RotateToFace;
                    } else {
                        return VelocityCommand {
                            linear_mps: sat(cfg.kt * rho, cfg.max_linear_mps),
                            angular_radps: sat(cfg.kr * alpha, cfg.max_angular_radps),
                        };
                    }
                }
                RtrPhase::RotateToHeading => match target.theta {
                    Some(th) if wrap_angle(th - pose.theta).abs() >= cfg.heading_tolerance_rad => {
                        let e = wrap_angle(th - pose.theta);
                        return VelocityCommand {
                            linear_mps: 0.0,
                            angular_radps: sat(cfg.kr * e, cfg.max_angular_radps),
                        };
                    }
                    _ => self.phase = RtrPhase::Done,
                },
                RtrPhase::Done => return VelocityCommand::default(),
            }
        }
        VelocityCommand::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Integrates unicycle motion exactly enough for a controller test (1 ms steps).
    fn drive(pose: &mut Pose2, cmd: VelocityCommand, dt: f64) {
        let n = 100;
        let h = dt / n as f64;
        for _ in 0..n {
            pose.x += cmd.linear_mps * pose.theta.cos() * h;
            pose.y += cmd.linear_mps * pose.theta.sin() * h;
            pose.theta = wrap_angle(pose.theta + cmd.angular_radps * h);
        }
    }

    #[test]
    fn first_command_turns_in_place_toward_the_target() {
        let mut c = RtrController::default();
        let cmd = c.command(
            &Pose2::default(),
            &Waypoint {
                x: 0.0,
                y: 1.0,
                theta: None,
            },
            &RtrConfig::default(),
        );
        assert_eq!(cmd.linear_mps, 0.0);
        assert_eq!(cmd.angular_radps, 0.1, "saturated at the report's 0.1");
        let cmd = c.command(
            &Pose2::default(),
            &Waypoint {
                x: 0.0,
                y: -1.0,
                theta: None,
            },
            &RtrConfig::default(),
        );
        assert_eq!(cmd.angular_radps, -0.1);
    }

    #[test]
    fn reaches_waypoint_and_final_heading() {
        let cfg = RtrConfig::default();
        let target = Waypoint {
            x: 1.0,
            y: 0.5,
            theta: Some(-1.0),
        };
        let mut pose = Pose2::new(0.0, 0.0, 2.0);
        let mut c = RtrController::default();
        let mut t = 0.0;
        while c.phase != RtrPhase::Done && t < 200.0 {
            let cmd = c.command(&pose, &target, &cfg);
            assert!(cmd.linear_mps.abs() <= 0.1 + 1e-12 && cmd.angular_radps.abs() <= 0.1 + 1e-12);
            drive(&mut pose, cmd, 0.1);
            t += 0.1;
        }
        assert_eq!(c.phase, RtrPhase::Done, "not done after {t} s: {pose:?}");
        assert!(
            pose.distance(&Pose2::new(1.0, 0.5, 0.0)) < cfg.position_tolerance_m + 0.01,
            "{pose:?}"
        );
        assert!(
            wrap_angle(pose.theta + 1.0).abs() < cfg.heading_tolerance_rad,
            "{pose:?}"
        );
    }

    #[test]
    fn heading_correction_steers_back_to_the_line() {
        let cfg = RtrConfig::default();
        let mut c = RtrController {
            phase: RtrPhase::Translate,
        };
        // Slightly left of the line to the target: steer right while driving.
        let cmd = c.command(
            &Pose2::new(0.0, 0.0, 0.2),
            &Waypoint {
                x: 1.0,
                y: 0.0,
                theta: None,
            },
            &cfg,
        );
        assert!(cmd.linear_mps > 0.0 && cmd.angular_radps < 0.0);
        assert!((cmd.angular_radps - (-0.1)).abs() < 1e-12);
    }
}

//! Manual driving (a browser's *Drive Mode*): while a command is held, the controller
//! sends it, clamped to its own speed limits, instead of following the mission.
//!
//! Whoever sets the command (the view, between ticks) also takes it back when its
//! keys are released or go quiet; the mission then resumes where it was.

use bevy_ecs::prelude::*;

use super::rtr::RtrConfig;
use crate::sensor::VelocityCommand;

/// The manual command, if one is held (none by default: the mission drives).
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct Teleop {
    /// The command asked for (clamped when it is sent).
    pub command: Option<VelocityCommand>,
}

/// `cmd` within the controller's speed limits; non-finite parts stop.
pub fn clamp_command(cmd: VelocityCommand, cfg: &RtrConfig) -> VelocityCommand {
    let clamp = |v: f64, max: f64| {
        if v.is_finite() {
            v.clamp(-max, max)
        } else {
            0.0
        }
    };
    VelocityCommand {
        linear_mps: clamp(cmd.linear_mps, cfg.max_linear_mps),
        angular_radps: clamp(cmd.angular_radps, cfg.max_angular_radps),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_are_clamped_to_the_limits_and_nan_stops() {
        let cfg = RtrConfig::default();
        let c = clamp_command(
            VelocityCommand {
                linear_mps: 5.0,
                angular_radps: -5.0,
            },
            &cfg,
        );
        assert_eq!(c.linear_mps, cfg.max_linear_mps);
        assert_eq!(c.angular_radps, -cfg.max_angular_radps);
        let n = clamp_command(
            VelocityCommand {
                linear_mps: f64::NAN,
                angular_radps: 0.05,
            },
            &cfg,
        );
        assert_eq!(n.linear_mps, 0.0);
        assert_eq!(n.angular_radps, 0.05);
    }
}

//! What an MBOT_SYSTEM_RESET does to botlab, and the mode SLAM_STATUS reports
//! (`../shared/docs/mbot-stack-2024.md`, section 3), without ECS.
//!
//! The stock SLAM starts a new instance for each reset; botlab keeps one stack and
//! changes its mode between ticks, with the cockpit's rules (`view::map_requests`):
//! - full_slam without retain_pose ("Reset Map", or "Mapping Mode" from localization,
//!   which the Web App confirms as overwriting the map): the map is cleared and
//!   mapping starts again from the current estimate;
//! - full_slam with retain_pose: SLAM on the map as it is;
//! - localization_only: localize on the map as it is, which stops changing (botlab
//!   keeps its pose either way: without retain_pose the stock SLAM would spread its
//!   particles over the map);
//! - idle: SLAM stops publishing, and the map stops changing;
//! - mapping_only needs true poses and action_only is not a botlab mode: refused.

use crate::core::{LocalizationState, Mode};
use crate::lcm::mbot2024::slam_mode;
use crate::view::map_requests::switch_mode;

/// What a reset changes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ResetPlan {
    /// The stack's mode from the next tick.
    pub mode: Mode,
    /// Forget the map built so far.
    pub clear_map: bool,
    /// SLAM reports idle and publishes no pose, particles or map.
    pub idle: bool,
    /// What was done, for the log.
    pub words: String,
}

/// The `slam_mode` SLAM_STATUS carries for the stack in `mode` (`idle`: switched off).
pub fn status_mode(mode: Mode, idle: bool) -> i32 {
    match (idle, mode) {
        (true, _) => slam_mode::IDLE,
        (false, Mode::Slam) => slam_mode::FULL_SLAM,
        (false, Mode::Localization) => slam_mode::LOCALIZATION_ONLY,
        (false, Mode::Mapping) => slam_mode::MAPPING_ONLY,
    }
}

/// The plan for a reset to `requested` (keeping the pose if `retain_pose`) from
/// `mode` (idle or not: the stack's mode is the same), with the filter in `state`;
/// `Err`: why it is refused.
pub fn plan_reset(
    mode: Mode,
    requested: i32,
    retain_pose: bool,
    state: LocalizationState,
) -> Result<ResetPlan, String> {
    let plan = |mode, clear_map, idle, words: &str| ResetPlan {
        mode,
        clear_map,
        idle,
        words: words.to_string(),
    };
    match requested {
        slam_mode::IDLE => Ok(plan(
            if mode == Mode::Slam {
                Mode::Localization
            } else {
                mode
            },
            false,
            true,
            "idle: SLAM stopped (the map is kept as it is)",
        )),
        slam_mode::FULL_SLAM if !retain_pose && mode != Mode::Mapping => Ok(plan(
            Mode::Slam,
            true,
            false,
            "full SLAM on a new map from the current pose",
        )),
        slam_mode::FULL_SLAM => {
            switch_mode(mode, Mode::Slam, state).map(|w| plan(Mode::Slam, false, false, &w))
        }
        slam_mode::LOCALIZATION_ONLY => switch_mode(mode, Mode::Localization, state).map(|w| {
            let words = if retain_pose {
                w
            } else {
                format!("{w} (botlab keeps its pose: no global relocalization)")
            };
            plan(Mode::Localization, false, false, &words)
        }),
        slam_mode::MAPPING_ONLY => {
            switch_mode(mode, Mode::Mapping, state).map(|w| plan(Mode::Mapping, false, false, &w))
        }
        slam_mode::ACTION_ONLY => Err("action_only (1) is not a botlab mode".into()),
        other => Err(format!(
            "slam_mode {other} is not a mode (-1, 0, 1, 2, 3 or 99)"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use LocalizationState::Tracking;

    #[test]
    fn the_web_apps_sequence_moves_through_the_modes() {
        // From SLAM: Localization toggle off -> idle; then localization; then "Mapping
        // Mode" (confirmed): a new map; then Mapping Mode off: localization, pose kept.
        let p = plan_reset(Mode::Slam, 99, false, Tracking).unwrap();
        assert!(p.idle && !p.clear_map && p.mode == Mode::Localization);
        assert_eq!(status_mode(p.mode, p.idle), 99);
        let p = plan_reset(p.mode, 2, false, Tracking).unwrap();
        assert_eq!(
            (p.mode, p.idle, p.clear_map),
            (Mode::Localization, false, false)
        );
        assert_eq!(status_mode(p.mode, p.idle), 2);
        let p = plan_reset(p.mode, 3, false, Tracking).unwrap();
        assert_eq!((p.mode, p.idle, p.clear_map), (Mode::Slam, false, true));
        assert_eq!(status_mode(p.mode, p.idle), 3);
        let p = plan_reset(p.mode, 2, true, Tracking).unwrap();
        assert_eq!((p.mode, p.clear_map), (Mode::Localization, false));
        // SLAM, "Reset Map": the map is cleared.
        assert!(
            plan_reset(Mode::Slam, 3, false, Tracking)
                .unwrap()
                .clear_map
        );
    }

    #[test]
    fn what_botlab_cannot_do_is_refused() {
        assert!(plan_reset(Mode::Slam, 1, false, Tracking).is_err());
        assert!(plan_reset(Mode::Slam, 7, false, Tracking).is_err());
        assert!(plan_reset(Mode::Slam, 0, false, Tracking).is_err());
        assert!(plan_reset(Mode::Mapping, 3, false, Tracking).is_err());
        // Back to SLAM on the map as it is, only from a pose the filter is sure of.
        assert!(plan_reset(Mode::Localization, 3, true, LocalizationState::Lost).is_err());
    }
}

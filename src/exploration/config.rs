//! The explorer's parameters (the `exploration` table of a scenario) and their checks.

use serde::{Deserialize, Serialize};

use super::frontier::FrontierConfig;

/// The explorer's parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExplorationConfig {
    /// Frontier detection and choice.
    pub frontier: FrontierConfig,
    /// Time spent still at the start to build a first map, s. Default 1.0.
    pub initial_wait_s: f64,
    /// While driving to a frontier, the choice is re-checked this often, s. Default 3.0.
    pub recheck_period_s: f64,
    /// The run is done when the robot has stopped within this distance of home by its
    /// estimate, m. Default 0.02 (the controller's position tolerance).
    pub home_tolerance_m: f64,
    /// Attempts to drive home before giving up. Default 5.
    pub home_attempts: u32,
    /// Once the attempts are spent, a stop within this distance of home (by the
    /// estimate) still ends the run at home; farther is `Failed`, m. Default 0.05.
    pub home_close_enough_m: f64,
    /// Time stopped at home before the estimate is judged, s: the filter weighs a few
    /// more scans taken at rest. Default 1.0.
    pub home_settle_s: f64,
    /// A frontier goal stalls when the robot made no progress along its path and none
    /// of its turn for this long, s. Default 30.
    pub stall_timeout_s: f64,
    /// Progress along the path: the distance left fell this much below its lowest, m.
    /// Default 0.05.
    pub min_progress_m: f64,
    /// Progress of a turn: the turn left fell this much below its lowest, rad.
    /// Default 0.1.
    pub min_turn_progress_rad: f64,
    /// Failed approach points near a frontier before it is given up. Default 3.
    pub attempts_per_frontier: u32,
    /// A failed approach point is forgotten once the map within `retry_radius_m` of it
    /// knows this many more cells than when it failed. Default 20 (0.05 m² at 0.05 m).
    pub retry_new_cells: u32,
    /// Radius around a failed approach point watched for map changes, m. Default 0.6.
    pub retry_radius_m: f64,
}

impl Default for ExplorationConfig {
    fn default() -> Self {
        Self {
            frontier: FrontierConfig::default(),
            initial_wait_s: 1.0,
            recheck_period_s: 3.0,
            home_tolerance_m: 0.02,
            home_attempts: 5,
            home_close_enough_m: 0.05,
            home_settle_s: 1.0,
            stall_timeout_s: 30.0,
            min_progress_m: 0.05,
            min_turn_progress_rad: 0.1,
            attempts_per_frontier: 3,
            retry_new_cells: 20,
            retry_radius_m: 0.6,
        }
    }
}

impl ExplorationConfig {
    /// Checks the values; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        crate::core::config_file::require_positive(&[
            ("frontier.reach_radius_m", self.frontier.reach_radius_m),
            ("recheck_period_s", self.recheck_period_s),
            ("home_tolerance_m", self.home_tolerance_m),
            ("home_close_enough_m", self.home_close_enough_m),
            ("stall_timeout_s", self.stall_timeout_s),
            ("min_progress_m", self.min_progress_m),
            ("min_turn_progress_rad", self.min_turn_progress_rad),
            ("retry_radius_m", self.retry_radius_m),
        ])?;
        crate::core::config_file::require_non_negative(&[
            ("frontier.min_length_m", self.frontier.min_length_m),
            (
                "frontier.blacklist_radius_m",
                self.frontier.blacklist_radius_m,
            ),
            ("initial_wait_s", self.initial_wait_s),
            ("home_settle_s", self.home_settle_s),
        ])?;
        if self.attempts_per_frontier == 0 || self.retry_radius_m > 5.0 {
            return Err(
                "attempts_per_frontier must be at least 1, retry_radius_m at most 5".into(),
            );
        }
        Ok(())
    }
}

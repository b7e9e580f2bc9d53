//! Typed configuration of the stack (the `stack:` part of a scenario or robot config).
//!
//! Every struct rejects unknown fields and documents its defaults on the field; values
//! are checked by `validate` at load time, and the error names the field.

use bevy_ecs::prelude::Resource;
use serde::{Deserialize, Serialize};

use crate::app::Mode;
use crate::control::RtrConfig;
use crate::exploration::ExplorationConfig;
use crate::localization::{
    ActionModelConfig, KldConfig, RecoveryConfig, ResamplePolicy, SensorModelConfig,
};
use crate::mapping::ScanInsertConfig;
use crate::planning::astar::AstarConfig;

/// Checks that every named value is finite and > 0; the error names the first that
/// is not.
pub fn require_positive(fields: &[(&str, f64)]) -> Result<(), String> {
    match fields.iter().find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
        Some((name, v)) => Err(format!("{name} must be finite and > 0 (got {v})")),
        None => Ok(()),
    }
}

/// Checks that every named value is finite and >= 0; the error names the first that
/// is not.
pub fn require_non_negative(fields: &[(&str, f64)]) -> Result<(), String> {
    match fields.iter().find(|(_, v)| !(v.is_finite() && *v >= 0.0)) {
        Some((name, v)) => Err(format!("{name} must be finite and >= 0 (got {v})")),
        None => Ok(()),
    }
}

/// Size and resolution of the map the stack builds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MapConfig {
    /// Side of the square map, centred on the world origin, m. Default 10.
    pub size_m: f64,
    /// Cell size, m. Default 0.05.
    pub meters_per_cell: f64,
    /// How scans change the map (hit +3, miss -1, 5 m beams by default).
    pub insert: ScanInsertConfig,
}

impl Default for MapConfig {
    fn default() -> Self {
        Self {
            size_m: 10.0,
            meters_per_cell: 0.05,
            insert: ScanInsertConfig::default(),
        }
    }
}

/// The most particles a configuration may ask for (about 160 times what two cores
/// weigh at 10 Hz; some 400 MB of particles).
pub const MAX_PARTICLES: usize = 10_000_000;

/// The particle filter's parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FilterConfig {
    /// Number of particles, at most [`MAX_PARTICLES`]. Default 1000.
    pub particles: usize,
    /// Odometry action model noise (defaults cover real MBot odometry; `report` values
    /// are rot 0.01, trans 0.05).
    pub action_model: ActionModelConfig,
    /// Sensor model. Default: likelihood field.
    pub sensor_model: SensorModelConfig,
    /// When to resample. Default: when N_eff < 0.5 N.
    pub resample: ResamplePolicy,
    /// Initial position spread around the start pose, m. Default 0 (the start is known).
    pub initial_xy_std_m: f64,
    /// Initial heading spread, rad. Default 0.
    pub initial_theta_std_rad: f64,
    /// Correct beams for the motion during a scan with odometry. Default true.
    pub deskew: bool,
    /// Global start, confidence, the lost state and augmented MCL recovery (acting in
    /// localization mode only; see `localization::recovery`).
    pub recovery: RecoveryConfig,
    /// Adaptive particle count (KLD sampling). Default off.
    pub kld: KldConfig,
}

impl Default for FilterConfig {
    fn default() -> Self {
        Self {
            particles: 1000,
            action_model: ActionModelConfig::default(),
            sensor_model: SensorModelConfig::default(),
            resample: ResamplePolicy::default(),
            initial_xy_std_m: 0.0,
            initial_theta_std_rad: 0.0,
            deskew: true,
            recovery: RecoveryConfig::default(),
            kld: KldConfig::default(),
        }
    }
}

impl FilterConfig {
    /// The report's models: Table II action noise, Algorithm 2 scoring, resampling every
    /// scan. Kept selectable as the baseline; it localizes no better than odometry.
    pub fn report() -> Self {
        Self {
            action_model: ActionModelConfig::report(),
            sensor_model: SensorModelConfig::Report(Default::default()),
            resample: ResamplePolicy::Always,
            deskew: false,
            ..Default::default()
        }
    }
}

/// All parameters of the stack: mode, filter, map, controller.
#[derive(Resource, Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StackConfig {
    /// Mapping, localization or SLAM. Default SLAM.
    pub mode: Mode,
    /// The particle filter.
    pub filter: FilterConfig,
    /// The map being built.
    pub map: MapConfig,
    /// The waypoint controller (report Table I gains by default).
    pub controller: RtrConfig,
    /// A*. Default: wall cost on, and a clearance `robot_radius_m` of 0.15 m: the
    /// MBot's 0.1 m plus 0.05 m for localization and tracking error, since simplified
    /// paths run straight along the edge of the allowed region (the course's A* test
    /// judges at 0.1 m and `botlab astar-test` uses that).
    pub planning: AstarConfig,
    /// Frontier exploration.
    pub exploration: ExplorationConfig,
}

impl Default for StackConfig {
    fn default() -> Self {
        Self {
            mode: Mode::default(),
            filter: FilterConfig::default(),
            map: MapConfig::default(),
            controller: RtrConfig::default(),
            planning: AstarConfig {
                robot_radius_m: 0.15,
                ..AstarConfig::default()
            },
            exploration: ExplorationConfig::default(),
        }
    }
}

impl StackConfig {
    /// Reads and checks a stack configuration file (RON); errors name the file, line
    /// and field.
    pub fn load(path: &std::path::Path) -> Result<Self, crate::scenario::ScenarioError> {
        let file = path.display().to_string();
        Self::parse(&crate::scenario::read_config_text(path)?, &file)
    }

    /// Parses and checks stack configuration text (RON); `file` names it in errors,
    /// with the line and column of a syntax error or the path of a bad value.
    pub fn parse(text: &str, file: &str) -> Result<Self, crate::scenario::ScenarioError> {
        use crate::scenario::{ScenarioError, parse_ron};
        let c: Self = parse_ron(text, file)?;
        c.validate().map_err(|message| ScenarioError::Invalid {
            file: file.to_string(),
            field: "stack".into(),
            message,
        })?;
        Ok(c)
    }

    /// Checks all values; the error names the field path.
    pub fn validate(&self) -> Result<(), String> {
        let f = &self.filter;
        if f.particles == 0 && self.mode != Mode::Mapping {
            return Err("filter.particles must be > 0".into());
        }
        // The particles are allocated when the run starts: a count past this is a typo,
        // and 2^64 - 1 failed the allocation instead of naming the field.
        if f.particles > MAX_PARTICLES {
            return Err(format!(
                "filter.particles must be at most {MAX_PARTICLES} (got {})",
                f.particles
            ));
        }
        if !(f.initial_xy_std_m >= 0.0 && f.initial_theta_std_rad >= 0.0) {
            return Err("filter.initial_xy_std_m and initial_theta_std_rad must be >= 0".into());
        }
        if let ResamplePolicy::BelowEffectiveFraction(v) = f.resample
            && !(v > 0.0 && v <= 1.0)
        {
            return Err(format!(
                "filter.resample: BelowEffectiveFraction must be in (0, 1] (got {v})"
            ));
        }
        f.action_model
            .validate()
            .map_err(|e| format!("filter.action_model.{e}"))?;
        f.sensor_model
            .validate()
            .map_err(|e| format!("filter.sensor_model.{e}"))?;
        f.recovery
            .validate()
            .map_err(|e| format!("filter.recovery.{e}"))?;
        f.kld.validate().map_err(|e| format!("filter.kld.{e}"))?;
        if !(self.map.size_m > 0.0
            && self.map.meters_per_cell > 0.0
            && self.map.size_m / self.map.meters_per_cell <= 20000.0)
        {
            return Err(
                "map.size_m and map.meters_per_cell must be > 0, at most 20000 cells a side".into(),
            );
        }
        self.map
            .insert
            .validate()
            .map_err(|e| format!("map.insert.{e}"))?;
        self.controller
            .validate()
            .map_err(|e| format!("controller.{e}"))?;
        Ok(())
    }
}

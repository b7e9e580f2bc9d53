//! Typed configuration of the stack (the `stack:` part of a scenario or robot config).
//!
//! Every struct rejects unknown fields and documents its defaults on the field; values
//! are checked by `validate` at load time, and the error names the field. Each part is
//! defined with its algorithm (`localization::config`, `mapping::config`, ...); the
//! assembler (`app`) hands each plugin its own part as a resource.

use serde::{Deserialize, Serialize};

use crate::control::RtrConfig;
use crate::core::Mode;
use crate::core::config_file::{ConfigError, parse_ron, read_config_text};
use crate::exploration::ExplorationConfig;
use crate::localization::config::FilterConfig;
use crate::mapping::config::MapConfig;
use crate::planning::astar::AstarConfig;

/// All parameters of the stack: mode, filter, map, controller.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
    /// judges at 0.1 m and `botlab astar-test` uses that); where no path exists at
    /// that, an escape clearance `escape_radius_m` of 0.12 m.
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
                escape_radius_m: Some(0.12),
                ..AstarConfig::default()
            },
            exploration: ExplorationConfig::default(),
        }
    }
}

impl StackConfig {
    /// Reads and checks a stack configuration file (RON); errors name the file, line
    /// and field.
    pub fn load(path: &std::path::Path) -> Result<Self, ConfigError> {
        let file = path.display().to_string();
        Self::parse(&read_config_text(path)?, &file)
    }

    /// Parses and checks stack configuration text (RON); `file` names it in errors,
    /// with the line and column of a syntax error or the path of a bad value.
    pub fn parse(text: &str, file: &str) -> Result<Self, ConfigError> {
        let c: Self = parse_ron(text, file)?;
        c.validate().map_err(|message| ConfigError::Invalid {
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
        f.validate()?;
        self.map.validate()?;
        self.controller
            .validate()
            .map_err(|e| format!("controller.{e}"))?;
        self.exploration
            .validate()
            .map_err(|e| format!("exploration.{e}"))?;
        Ok(())
    }
}

/// Command-line changes to a stack configuration, applied in one place for every
/// driver: the model set first, then the mode and the particle count.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StackOverrides {
    /// Use the report's models (Table II noise, Algorithm 2 scores), keeping the count.
    pub report_models: bool,
    /// Replaces the mode.
    pub mode: Option<Mode>,
    /// Replaces the particle count.
    pub particles: Option<usize>,
}

impl StackOverrides {
    /// `stack` with the overrides applied.
    pub fn apply(&self, mut stack: StackConfig) -> StackConfig {
        if self.report_models {
            stack.filter = FilterConfig {
                particles: stack.filter.particles,
                ..FilterConfig::report()
            };
        }
        if let Some(mode) = self.mode {
            stack.mode = mode;
        }
        if let Some(n) = self.particles {
            stack.filter.particles = n;
        }
        stack
    }
}

/// The default stack as commented RON (`assets/stacks/default.ron`, made by
/// `assets/stacks/make_default.py` from `botlab config --plain` and the fields' doc
/// comments): what `botlab config` prints.
pub const DEFAULT_STACK_RON: &str = include_str!("../assets/stacks/default.ron");

/// The default stack as plain RON, one field a line.
pub fn default_stack_plain() -> String {
    let pretty = ron::ser::PrettyConfig::new().indentor("    ".to_string());
    ron::ser::to_string_pretty(&StackConfig::default(), pretty).expect("the stack serializes")
        + "\n"
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The field names of a RON value, as dotted paths.
    fn paths(v: &ron::Value, prefix: &str, out: &mut Vec<String>) {
        if let ron::Value::Map(m) = v {
            for (k, v) in m.iter() {
                let key = match k {
                    ron::Value::String(s) => s.clone(),
                    other => format!("{other:?}"),
                };
                let p = format!("{prefix}{key}");
                paths(v, &format!("{p}."), out);
                out.push(p);
            }
        }
    }

    #[test]
    fn the_printed_default_stack_loads_back_unchanged_and_names_every_field() {
        let parsed = StackConfig::parse(DEFAULT_STACK_RON, "default.ron").unwrap();
        assert_eq!(parsed, StackConfig::default());
        // Every field is written out (a field left out would load as its default and
        // pass the equality above unseen).
        let (mut written, mut all) = (Vec::new(), Vec::new());
        paths(
            &ron::from_str::<ron::Value>(DEFAULT_STACK_RON).unwrap(),
            "",
            &mut written,
        );
        paths(
            &ron::from_str::<ron::Value>(&default_stack_plain()).unwrap(),
            "",
            &mut all,
        );
        written.sort();
        all.sort();
        assert_eq!(written, all);
        assert!(
            DEFAULT_STACK_RON.matches("//").count() > 30,
            "the fields are commented"
        );
    }
}

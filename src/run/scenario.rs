//! Scenario files (`scenarios/*.ron`): a world, a start pose, the robot, sensor and
//! noise parameters, the stack's parameters, the task, a duration and a seed.
//!
//! Loading names the file on every error: RON syntax errors and unknown or missing
//! fields come with the line and column, value errors with the field path. Paths inside
//! a scenario are relative to the scenario file (never to the working directory), and
//! errors name the scenario, the field and the resolved path. The default scenario and
//! the assets it and the shipped scenarios use are embedded in the binary, so `botlab
//! run` works from any directory and after `cargo install`.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::config::StackConfig;
use crate::control::task::{MAX_LOOPER_LAPS, Task};
use crate::core::config_file::{ConfigError, parse_ron, read_config_text};
use crate::geometry::Pose2;
use crate::mapping::OccupancyGrid;
use crate::output::coverage::reachable_area;
use crate::sim::arena_gen::{ArenaConfig, generate};
use crate::sim::diff_drive::RobotConfig;
use crate::sim::faults::FaultsConfig;
use crate::sim::lidar_sim::LidarConfig;
use crate::sim::wheel_odometry::OdometryNoiseConfig;
use crate::sim::world::AsciiWorld;

/// The files of `assets/` that the shipped scenarios use, embedded, by their path from
/// the repository's root. Only the embedded default scenario reads them.
pub const EMBEDDED_ASSETS: &[(&str, &str)] = &[
    (
        "assets/hex_arena.map",
        include_str!("../../assets/hex_arena.map"),
    ),
    (
        "assets/dungeon.map",
        include_str!("../../assets/dungeon.map"),
    ),
];

/// The name the embedded files go by in messages.
const EMBEDDED: &str = "<embedded>";

/// The default scenario (what `botlab run` with no file, and `cargo run`, execute).
pub const DEFAULT_SCENARIO: (&str, &str) = (
    "scenarios/dungeon_explorer.ron",
    include_str!("../../scenarios/dungeon_explorer.ron"),
);

/// Where the true world comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum WorldSource {
    /// A course `.map` file (occupied cells are walls), relative to the scenario.
    MapFile(String),
    /// A world drawn in the scenario itself.
    Ascii(AsciiWorld),
    /// A seeded arena (`sim::arena_gen`): a maze of rooms and corridors, or a building
    /// (`kind: Building`). The scenario's `start` is used as given and must lie inside
    /// it (the error gives the arena's own; `botlab explore-suite` sets it to that).
    Generated(ArenaConfig),
}

/// A scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name; outputs go to `out/<name>` by default.
    pub name: String,
    /// The true world.
    pub world: WorldSource,
    /// The true start pose (the stack starts there too unless told otherwise).
    pub start: Pose2,
    /// Robot geometry and limits (MBot Classic by default).
    #[serde(default)]
    pub robot: RobotConfig,
    /// Simulated wheel odometry errors (set from the course log by default).
    #[serde(default)]
    pub odometry_noise: OdometryNoiseConfig,
    /// Simulated RPLidar A1.
    #[serde(default)]
    pub lidar: LidarConfig,
    /// The stack's parameters.
    #[serde(default)]
    pub stack: StackConfig,
    /// What the robot does.
    pub task: Task,
    /// Longest simulated time, s; the run ends earlier when the task completes.
    pub duration_s: f64,
    /// Seed of every random stream (simulator and filter).
    pub seed: u64,
    /// A map to start from (course `.map`, relative to the scenario): the map to
    /// localize on in `Localization` mode (default there: the true world itself), or a
    /// saved map for SLAM to continue.
    #[serde(default)]
    pub prior_map: Option<String>,
    /// The stack is told the start pose. Default true; false is a global start: the
    /// particles spread over the map's free space (localization mode only).
    #[serde(default = "yes")]
    pub start_known: bool,
    /// Faults of the simulated robot and world (see `sim::faults`). Default none.
    #[serde(default)]
    pub faults: FaultsConfig,
    /// Directory the scenario was read from (paths resolve against it).
    #[serde(skip)]
    pub base_dir: PathBuf,
    /// The file the scenario was read from, as named in errors.
    #[serde(skip)]
    pub file: String,
    /// The scenario is the embedded default: its paths resolve among [`EMBEDDED_ASSETS`].
    #[serde(skip)]
    pub embedded: bool,
}

fn yes() -> bool {
    true
}

impl Scenario {
    /// Reads and checks a scenario file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let file = path.display().to_string();
        let text = read_config_text(path)?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::parse(&text, &file, base)
    }

    /// Parses and checks scenario text; `file` names it in errors.
    pub fn parse(text: &str, file: &str, base_dir: PathBuf) -> Result<Self, ConfigError> {
        let mut s: Scenario = parse_ron(text, file)?;
        s.base_dir = base_dir;
        s.file = file.to_string();
        s.validate()
            .map_err(|(field, message)| ConfigError::Invalid {
                file: file.to_string(),
                field,
                message,
            })?;
        Ok(s)
    }

    /// The embedded default scenario.
    pub fn default_scenario() -> Self {
        let mut s = Self::parse(
            DEFAULT_SCENARIO.1,
            &format!("{EMBEDDED}/{}", DEFAULT_SCENARIO.0),
            PathBuf::from("scenarios"),
        )
        .expect("the embedded scenario is valid");
        s.embedded = true;
        s
    }

    fn validate(&self) -> Result<(), (String, String)> {
        fn field(f: &'static str) -> impl Fn(String) -> (String, String) {
            move |m| (f.to_string(), m)
        }
        self.robot.validate().map_err(field("robot"))?;
        self.lidar.validate().map_err(field("lidar"))?;
        self.odometry_noise
            .validate()
            .map_err(field("odometry_noise"))?;
        self.stack.validate().map_err(field("stack"))?;
        self.faults.validate().map_err(field("faults"))?;
        if !self.start_known && self.stack.mode != crate::core::Mode::Localization {
            return Err((
                "start_known".into(),
                "false (a global start) needs stack.mode: Localization".into(),
            ));
        }
        match &self.world {
            WorldSource::Ascii(a) => a.validate().map_err(field("world"))?,
            WorldSource::Generated(a) => a.validate().map_err(field("world"))?,
            WorldSource::MapFile(_) => {}
        }
        if !(self.duration_s > 0.0 && self.duration_s.is_finite()) {
            return Err(("duration_s".into(), "must be a finite number > 0".into()));
        }
        // The waypoints of every lap are made up front, so laps is bounded: 2^31 laps
        // asked for 256 GB of waypoints (a `laps` typo must be an error, not an abort).
        if let Task::Looper { laps, side_m } = &self.task
            && (!(1..=MAX_LOOPER_LAPS).contains(laps) || !(*side_m > 0.0 && side_m.is_finite()))
        {
            return Err((
                "task".into(),
                format!("Looper needs 1 <= laps <= {MAX_LOOPER_LAPS} and a finite side_m > 0"),
            ));
        }
        if ![self.start.x, self.start.y, self.start.theta]
            .iter()
            .all(|v| v.is_finite())
        {
            return Err(("start".into(), "must be finite".into()));
        }
        if let WorldSource::Generated(a) = &self.world {
            self.check_generated_start(a)?;
        }
        Ok(())
    }

    /// A generated world is not seen before it is drawn: the start must keep the
    /// robot's disc clear of its walls, and the error gives the world's own start.
    fn check_generated_start(&self, a: &ArenaConfig) -> Result<(), (String, String)> {
        let arena = generate(a).map_err(|e| ("world".to_string(), e))?;
        let reach = reachable_area(&arena.grid, &self.start, self.robot.robot_radius_m);
        // Inside: something reached, and nothing on the grid's edge (the outside).
        let g = arena.grid.geometry;
        let (w, h) = (g.width as i32, g.height as i32);
        let edge = |i: usize| {
            let c = g.cell_at(i);
            c.x == 0 || c.y == 0 || c.x == w - 1 || c.y == h - 1
        };
        if reach.iter().any(|r| *r) && !(0..g.len()).any(|i| reach[i] && edge(i)) {
            return Ok(());
        }
        let s = arena.start;
        Err((
            "start".into(),
            format!(
                "({}, {}) is not inside the generated world clear of its walls by robot_radius_m; its own start is (x: {:.3}, y: {:.3}, theta: {:.3})",
                self.start.x, self.start.y, s.x, s.y, s.theta
            ),
        ))
    }

    /// Reads a file named in the scenario's `field`: relative to the scenario's
    /// directory (the embedded table for the embedded default). Returns the resolved
    /// name and the text; the error names the scenario, the field and the resolved path.
    pub fn read_asset(&self, field: &str, rel: &str) -> Result<(String, String), String> {
        let resolved = normalize(&self.base_dir.join(rel));
        let fail = |why: String| format!("{}: {field}: {why}", self.file);
        if self.embedded {
            let key = resolved.to_string_lossy().replace('\\', "/");
            return EMBEDDED_ASSETS
                .iter()
                .find(|(n, _)| *n == key)
                .map(|(n, t)| (format!("{EMBEDDED}/{n}"), t.to_string()))
                .ok_or_else(|| fail(format!("{EMBEDDED}/{key}: not an embedded file")));
        }
        crate::core::text_file::read_to_string(&resolved)
            .map(|t| (resolved.display().to_string(), t))
            .map_err(|e| fail(format!("{}: {e}", resolved.display())))
    }

    /// The map the stack starts from (see [`Scenario::prior_map`]).
    pub fn prior_grid(&self) -> Result<Option<OccupancyGrid>, String> {
        match (&self.prior_map, self.stack.mode) {
            (Some(rel), _) => self.read_map_asset("prior_map", rel).map(Some),
            (None, crate::core::Mode::Localization) => self.world_grid().map(Some),
            (None, _) => Ok(None),
        }
    }

    fn read_map_asset(&self, field: &str, rel: &str) -> Result<OccupancyGrid, String> {
        if !self.embedded {
            // On disk any map format reads (a ROS YAML names its PGM beside it).
            let resolved = normalize(&self.base_dir.join(rel));
            return crate::mapping::map_io::read_any_map(&resolved)
                .map_err(|e| format!("{}: {field}: {e}", self.file));
        }
        let (name, text) = self.read_asset(field, rel)?;
        crate::mapping::map_file::parse_map(&text, &name).map_err(|e| e.to_string())
    }

    /// The true world's grid.
    pub fn world_grid(&self) -> Result<OccupancyGrid, String> {
        match &self.world {
            WorldSource::MapFile(rel) => self.read_map_asset("world", rel),
            WorldSource::Ascii(a) => a
                .to_world()
                .map(|w| w.grid)
                .map_err(|e| format!("world: {e}")),
            WorldSource::Generated(a) => generate(a)
                .map(|a| a.grid)
                .map_err(|e| format!("world: {e}")),
        }
    }
}

/// `p` with `.` and `a/..` removed, lexically (the embedded files have no directory
/// to ask; on disk the result names the same file for the paths scenarios use).
fn normalize(p: &Path) -> PathBuf {
    use std::path::Component;
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir
                if matches!(out.components().next_back(), Some(Component::Normal(_))) =>
            {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#####"(
        name: "t",
        world: Ascii((meters_per_cell: 0.1, rows: ["####", "#..#", "####"])),
        start: (x: 0.15, y: 0.15, theta: 0.0),
        task: Looper(laps: 1, side_m: 0.5),
        duration_s: 10.0,
        seed: 1,
    )"#####;

    #[test]
    fn minimal_scenario_loads_with_documented_defaults() {
        let s = Scenario::parse(MINIMAL, "t.ron", PathBuf::new()).unwrap();
        assert_eq!(s.stack, StackConfig::default());
        assert_eq!(s.task.waypoints(&s.start).len(), 4);
    }

    #[test]
    fn unknown_field_names_file_line_and_field() {
        let bad = MINIMAL.replace("seed: 1,", "seed: 1,\n        sed: 2,");
        let e = Scenario::parse(&bad, "bad.ron", PathBuf::new())
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("bad.ron:8:"), "{e}");
        assert!(e.contains("sed"), "{e}");
    }

    #[test]
    fn nested_unknown_field_and_bad_value_are_named() {
        let bad = MINIMAL.replace(
            "seed: 1,",
            "seed: 1,\n stack: (filter: (particles: 10, noise: 1)),",
        );
        let e = Scenario::parse(&bad, "bad.ron", PathBuf::new())
            .unwrap_err()
            .to_string();
        assert!(e.contains("bad.ron:8:") && e.contains("noise"), "{e}");
        let bad = MINIMAL.replace("seed: 1,", "seed: 1,\n stack: (filter: (particles: 0)),");
        let e = Scenario::parse(&bad, "bad.ron", PathBuf::new())
            .unwrap_err()
            .to_string();
        assert!(e.contains("bad.ron: stack: filter.particles"), "{e}");
        let bad = MINIMAL.replace("duration_s: 10.0", "duration_s: -1.0");
        let e = Scenario::parse(&bad, "bad.ron", PathBuf::new())
            .unwrap_err()
            .to_string();
        assert!(e.contains("duration_s"), "{e}");
    }

    #[test]
    fn looper_laps_and_side_are_bounded() {
        // 2^31 laps made `waypoints` ask for 256 GB (an abort, seen feeding the
        // ron_files fuzz target a crafted scenario); an infinite side, infinite waypoints.
        for task in [
            "Looper(laps: 2147483648, side_m: 0.5)",
            "Looper(laps: 10001, side_m: 0.5)",
            "Looper(laps: 0, side_m: 0.5)",
            "Looper(laps: 1, side_m: inf)",
        ] {
            let bad = MINIMAL.replace("Looper(laps: 1, side_m: 0.5)", task);
            let e = Scenario::parse(&bad, "laps.ron", PathBuf::new())
                .unwrap_err()
                .to_string();
            assert!(e.starts_with("laps.ron: task: Looper needs"), "{task}: {e}");
        }
        let ok = MINIMAL.replace("laps: 1,", "laps: 10000,");
        let s = Scenario::parse(&ok, "ok.ron", PathBuf::new()).unwrap();
        assert_eq!(s.task.waypoints(&s.start).len(), 40_000);
    }

    #[test]
    fn counts_that_size_allocations_are_bounded_and_named() {
        // A count of 2^64 - 1 passed validation, leaving the run to fail allocating it.
        for (extra, field) in [
            (
                "stack: (filter: (particles: 18446744073709551615)),",
                "filter.particles",
            ),
            (
                "lidar: (beams_per_turn: 18446744073709551615),",
                "lidar: beams_per_turn",
            ),
        ] {
            let bad = MINIMAL.replace("seed: 1,", &format!("seed: 1,\n {extra}"));
            let e = Scenario::parse(&bad, "n.ron", PathBuf::new())
                .unwrap_err()
                .to_string();
            assert!(e.starts_with("n.ron: ") && e.contains(field), "{e}");
        }
    }
}

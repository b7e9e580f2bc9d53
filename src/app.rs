//! The assembler: the one function that builds the stack, used by every driver (the
//! simulator, replay, the robot, the benchmark) and the tests alike. It only assembles;
//! the shared vocabulary is in [`crate::core`].
//!
//! A source plugin (simulator, replay or hardware) is the only thing that differs
//! between drivers. The stack's mode picks who writes the pose estimate: the particle
//! filter (SLAM, localization) or the known poses (mapping, where no filter runs).

use bevy_app::{App, Plugin};
use bevy_ecs::schedule::LogLevel;

use crate::config::StackConfig;
use crate::control::plugin::ControlPlugin;
use crate::control::task::Task;
use crate::core::schedule::configure_tick;
use crate::core::{CommandOut, Mode, RunSeed, SensorInbox, TickClock};
use crate::exploration::plugin::ExplorationPlugin;
use crate::geometry::Pose2;
use crate::localization::plugin::LocalizationPlugin;
use crate::mapping::OccupancyGrid;
use crate::mapping::plugin::MappingPlugin;
use crate::output::record::RecordPlugin;
use crate::planning::plugin::PlanningPlugin;
use crate::scan::{ScanConfig, ScanPlugin};

/// Everything the stack needs to start: its parameters, the initial pose, the seed, an
/// optional prior map (required in localization mode), and the task.
#[derive(Clone, Debug)]
pub struct StackSetup {
    /// The stack's parameters.
    pub config: StackConfig,
    /// Where the robot starts (the particles start here when `start_known`).
    pub start: Pose2,
    /// False for a global start: the particles spread over the prior map's free space
    /// (localization mode only).
    pub start_known: bool,
    /// The run's seed.
    pub seed: u64,
    /// A map to start from (localization; or SLAM continuing on a saved map).
    pub prior_map: Option<OccupancyGrid>,
    /// What the robot does (`None`: it stays put, as in a replay).
    pub task: Option<Task>,
}

/// Builds the app: the tick schedule, the shared resources, the core plugin set and
/// the given source plugin, with the task in place. Ambiguities in the schedule are
/// reported at `ambiguity` (tests use `LogLevel::Error`).
pub fn build_app(setup: &StackSetup, source: impl Plugin, ambiguity: LogLevel) -> App {
    let cfg = &setup.config;
    let mut app = App::empty();
    configure_tick(&mut app, ambiguity);
    app.insert_resource(TickClock::default())
        .insert_resource(RunSeed(setup.seed))
        .insert_resource(SensorInbox::default())
        .insert_resource(CommandOut::default())
        .insert_resource(cfg.mode);
    let first_map = cfg.map.initial_grid(setup.prior_map.as_ref());
    app.add_plugins(ScanPlugin::new(ScanConfig {
        min_range_m: cfg.map.insert.min_range_m,
        max_range_m: cfg.map.insert.max_range_m,
        deskew: cfg.filter.deskew,
    }));
    let mapping = MappingPlugin::new(first_map.clone(), cfg.map);
    match cfg.mode {
        Mode::Mapping => {
            app.add_plugins(mapping.with_known_poses(setup.start));
        }
        Mode::Localization | Mode::Slam => {
            let global_on = match (&setup.prior_map, cfg.mode, setup.start_known) {
                (Some(map), Mode::Localization, false) => Some(map),
                _ => None,
            };
            app.add_plugins((
                LocalizationPlugin::new(&cfg.filter, setup.start, global_on, setup.seed),
                mapping,
            ));
        }
    }
    let waypoints = setup
        .task
        .as_ref()
        .map(|t| t.waypoints(&setup.start))
        .unwrap_or_default();
    let explore_from = (setup.task == Some(Task::Explore)).then_some(setup.start);
    app.add_plugins((
        PlanningPlugin::new(&first_map, cfg.planning),
        ExplorationPlugin::new(cfg.exploration, explore_from),
        ControlPlugin::new(cfg.controller, waypoints),
        RecordPlugin,
        source,
    ));
    app
}

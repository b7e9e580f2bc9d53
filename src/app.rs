//! The application: the resources every plugin shares and the one function that builds
//! the core plugin set, used by `main` and the tests alike.
//!
//! A source plugin (simulator, replay or hardware) is the only thing that differs
//! between modes: it writes [`SensorInbox`] in `Sense` and reads [`CommandOut`] in
//! `Actuate`. The driver advances [`TickClock`] and runs the [`Tick`] schedule.

use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;
use bevy_ecs::schedule::LogLevel;
use serde::{Deserialize, Serialize};

use crate::config::StackConfig;
use crate::control::plugin::ControlPlugin;
use crate::exploration::plugin::ExplorationPlugin;
use crate::geometry::{Pose2, StampedPose};
use crate::localization::plugin::LocalizationPlugin;
use crate::localization::scan_points::ScanPoints;
use crate::mapping::plugin::MappingPlugin;
use crate::output::record::RecordPlugin;
use crate::planning::plugin::PlanningPlugin;
use crate::schedule::{TICK_PERIOD_S, Tick, configure_tick};
use crate::sensor::{Odometry, Scan, VelocityCommand};

/// Stepped time: the tick count and the time it stands for. Advanced by the driver
/// before each tick; no system reads the wall clock.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct TickClock {
    /// Ticks run so far.
    pub tick: u64,
    /// Time of the current tick, seconds.
    pub time_s: f64,
}

/// The run's seed; every random stream is derived from it.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunSeed(pub u64);

/// What the source delivered this tick. Cleared and written by the source in `Sense`.
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct SensorInbox {
    /// Completed lidar turns, oldest first.
    pub scans: Vec<Scan>,
    /// Odometry samples, oldest first.
    pub odometry: Vec<Odometry>,
    /// Reference poses (simulator truth, motion capture), for scoring only.
    pub truth: Vec<StampedPose>,
    /// Known poses for `mapping` mode (the truth in simulation, a log channel in replay).
    pub known_poses: Vec<StampedPose>,
    /// True once the source has nothing more to deliver (end of a log).
    pub finished: bool,
}

/// The scan being processed this tick, de-skewed to its reference time; `None` on
/// ticks without a new scan. Written in `Predict`.
#[derive(Resource, Clone, Debug, Default)]
pub struct CurrentScan {
    /// The beams in the robot frame at `time_s`.
    pub points: Option<ScanPoints>,
    /// Reference time of the scan (its last beam), seconds.
    pub time_s: f64,
    /// Scans that arrived but were skipped because a newer one came in the same tick.
    pub skipped_total: u64,
}

/// The pose estimate. Written in `Estimate`.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct PoseEstimate {
    /// Estimated pose at the latest scan.
    pub pose: Pose2,
    /// Time of `pose`, seconds.
    pub time_s: f64,
    /// The estimate carried forward to the current tick with odometry (what the
    /// controller steers by).
    pub pose_now: Pose2,
    /// True when `pose` was updated this tick.
    pub fresh: bool,
    /// True while the estimate can be steered by: once any estimate exists, and in
    /// localization mode only while the filter is [`LocalizationState::Tracking`].
    pub valid: bool,
    /// The filter's state (always `Tracking` outside localization mode).
    pub state: LocalizationState,
}

/// Where the particle filter stands (see `localization::recovery`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum LocalizationState {
    /// Following a pose it is confident of.
    #[default]
    Tracking,
    /// Global localization: started without a pose and not converged yet.
    Searching,
    /// Was tracking, and the scans stopped fitting the map.
    Lost,
}

/// The velocity command for the sinks. Written in `Control`.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct CommandOut(pub VelocityCommand);

/// Operating mode of the stack.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    /// Build a map from known poses (no particle filter).
    Mapping,
    /// Localize on a given map, which is never changed.
    Localization,
    /// Localize on the map being built, then update it.
    #[default]
    Slam,
}

/// Everything the core needs to start: the stack parameters, the initial pose, the
/// seed, and an optional prior map (required in localization mode).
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
    pub prior_map: Option<crate::mapping::OccupancyGrid>,
}

/// Builds the app: the tick schedule, the shared resources, the core plugin set (the
/// same in every mode) and the given source plugin. Ambiguities in the schedule are
/// reported at `ambiguity` (tests use `LogLevel::Error`).
pub fn build_app(setup: StackSetup, source: impl Plugin, ambiguity: LogLevel) -> App {
    let mut app = App::empty();
    configure_tick(&mut app, ambiguity);
    app.insert_resource(TickClock::default())
        .insert_resource(RunSeed(setup.seed))
        .insert_resource(SensorInbox::default())
        .insert_resource(CurrentScan::default())
        .insert_resource(CommandOut::default())
        .insert_resource(setup.config.clone());
    app.add_plugins((
        LocalizationPlugin::new(&setup),
        MappingPlugin::new(&setup),
        PlanningPlugin::new(&setup),
        ExplorationPlugin::new(&setup),
        ControlPlugin::new(&setup),
        RecordPlugin,
        source,
    ));
    app
}

/// Advances stepped time by one period and runs one tick.
pub fn step(app: &mut App) {
    {
        let mut clock = app.world_mut().resource_mut::<TickClock>();
        clock.tick += 1;
        clock.time_s = clock.tick as f64 * TICK_PERIOD_S;
    }
    app.world_mut().run_schedule(Tick);
}

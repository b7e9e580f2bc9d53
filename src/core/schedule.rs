//! The 10 Hz stage order, declared once.
//!
//! Every tick runs the [`Tick`] schedule, whose systems sit in the [`RobotSystems`] sets,
//! chained in the order below. A plugin puts each of its systems in one set and never
//! orders itself against another plugin's function. Schedule ambiguities (two systems
//! touching the same data with no order between them) are build errors in the tests.
//!
//! In simulation and replay a tick advances stepped time by 0.1 s and runs as fast as
//! the CPU allows; on the robot the driver waits for the wall clock between ticks.

use bevy_app::App;
use bevy_ecs::prelude::*;
use bevy_ecs::schedule::{LogLevel, ScheduleBuildSettings, ScheduleLabel};

use super::stage_times::StageTimes;

/// Period of one tick, seconds (10 Hz).
pub const TICK_PERIOD_S: f64 = 0.1;

/// The schedule run once per 10 Hz tick.
#[derive(ScheduleLabel, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Tick;

/// The stages of a tick, in execution order. Each says which plugin's systems run in
/// it and what they read and write (resources of `core` unless a plugin is named).
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RobotSystems {
    /// Sources (simulator, replay, hardware) write this tick's scans, odometry and
    /// reference poses into `SensorInbox`. Nothing else runs here.
    Sense,
    /// Scan preparation (`scan`): reads `SensorInbox`; keeps the pose histories and
    /// writes `PreparedScan` (the newest turn de-skewed, odometry and known pose at it).
    Prepare,
    /// Action model (`localization`): reads `PreparedScan`; moves `ParticleSet` by the
    /// odometry since the previous scan.
    Predict,
    /// Sensor model (`localization`): reads `PreparedScan`, `OccupancyMap`; weighs
    /// `ParticleSet`, updates augmented MCL's averages and `FilterHealth`.
    Weigh,
    /// Low-variance resampling (`localization`), with augmented MCL's injection and
    /// KLD's particle count: rewrites `ParticleSet`.
    Resample,
    /// The lost / recovery state machine (`localization`): reads `ParticleSet`,
    /// `PreparedScan`, `OccupancyMap`; steps Searching / Tracking / Lost, writes
    /// `FilterHealth`.
    Confidence,
    /// Writes `PoseEstimate`: the weighed particle mean (`localization`), or the known
    /// pose in mapping mode (`mapping`); carried forward to now by odometry.
    Estimate,
    /// Inserts `PreparedScan` into `OccupancyMap` at `PoseEstimate` (`mapping`; not in
    /// localization mode).
    Map,
    /// Brushfire (`planning`): brings `ObstacleDistances` up to date with `OccupancyMap`.
    Distances,
    /// A* (`planning`): plans `PathPlan`'s goal over `ObstacleDistances` from
    /// `PoseEstimate`; the simplified path becomes the `Mission`'s waypoints.
    Plan,
    /// Frontier selection (`exploration`): reads the map, distances, estimate, plan and
    /// mission; sets the next `PathPlan` goal and the exploration state.
    Explore,
    /// RTR control (`control`): turns the `Mission` and `PoseEstimate` into `CommandOut`.
    Control,
    /// Sinks (simulator, hardware) take `CommandOut`.
    Actuate,
    /// Records the run (`output`): reads everything, writes only `RunRecord`.
    Record,
}

impl RobotSystems {
    /// Every stage, in execution order.
    pub const ALL: [RobotSystems; 14] = [
        RobotSystems::Sense,
        RobotSystems::Prepare,
        RobotSystems::Predict,
        RobotSystems::Weigh,
        RobotSystems::Resample,
        RobotSystems::Confidence,
        RobotSystems::Estimate,
        RobotSystems::Map,
        RobotSystems::Distances,
        RobotSystems::Plan,
        RobotSystems::Explore,
        RobotSystems::Control,
        RobotSystems::Actuate,
        RobotSystems::Record,
    ];
}

/// Creates the [`Tick`] schedule with the stage order chained, single-threaded
/// (parallelism lives inside systems, with rayon), ambiguities reported at `ambiguity`,
/// and a [`StageTimes`] marker at every stage boundary.
pub fn configure_tick(app: &mut App, ambiguity: LogLevel) {
    let mut schedule = Schedule::new(Tick);
    schedule.set_build_settings(ScheduleBuildSettings {
        ambiguity_detection: ambiguity,
        ..Default::default()
    });
    schedule.set_executor(bevy_ecs::schedule::SingleThreadedExecutor::new());
    app.add_schedule(schedule);
    let all = RobotSystems::ALL;
    for pair in all.windows(2) {
        app.configure_sets(Tick, pair[0].before(pair[1]));
    }
    app.insert_resource(StageTimes::default());
    for k in 0..=all.len() {
        let mark = move |mut t: ResMut<StageTimes>| t.mark(k);
        match (k.checked_sub(1).map(|i| all[i]), all.get(k)) {
            (None, Some(&first)) => app.add_systems(Tick, mark.before(first)),
            (Some(prev), Some(&next)) => app.add_systems(Tick, mark.after(prev).before(next)),
            (Some(last), None) => app.add_systems(Tick, mark.after(last)),
            (None, None) => unreachable!("there are stages"),
        };
    }
}

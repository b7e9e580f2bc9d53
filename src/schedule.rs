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

/// Period of one tick, seconds (10 Hz).
pub const TICK_PERIOD_S: f64 = 0.1;

/// The schedule run once per 10 Hz tick.
#[derive(ScheduleLabel, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Tick;

/// The stages of a tick, in execution order.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RobotSystems {
    /// Sources (simulator, replay, hardware) write this tick's scans, odometry and
    /// reference poses into `SensorInbox`. Nothing else runs here.
    Sense,
    /// Reads the inbox; moves the particles by the odometry since the last scan
    /// (action model) and prepares the newest scan.
    Predict,
    /// Weighs the particles by the prepared scan against the map (sensor model).
    Weigh,
    /// Resamples the particles (low variance).
    Resample,
    /// Writes the pose estimate.
    Estimate,
    /// Inserts the scan into the occupancy grid at the estimate (not in localization).
    Map,
    /// Updates the obstacle distance grid from the occupancy grid.
    Distances,
    /// Plans a path to the current goal over the distance grid.
    Plan,
    /// Chooses the next exploration goal (frontiers) and the exploration state.
    Explore,
    /// Turns the path or waypoints and the pose estimate into a velocity command.
    Control,
    /// Sinks (simulator, hardware) take the velocity command.
    Actuate,
    /// Records the run's outputs (trajectories, metrics); reads everything, writes only
    /// the run record.
    Record,
}

/// Creates the [`Tick`] schedule with the stage order chained, single-threaded
/// (parallelism lives inside systems, with rayon), ambiguities reported at `ambiguity`.
pub fn configure_tick(app: &mut App, ambiguity: LogLevel) {
    let mut schedule = Schedule::new(Tick);
    schedule.set_build_settings(ScheduleBuildSettings {
        ambiguity_detection: ambiguity,
        ..Default::default()
    });
    schedule.set_executor(bevy_ecs::schedule::SingleThreadedExecutor::new());
    app.add_schedule(schedule);
    app.configure_sets(
        Tick,
        (
            RobotSystems::Sense,
            RobotSystems::Predict,
            RobotSystems::Weigh,
            RobotSystems::Resample,
            RobotSystems::Estimate,
            RobotSystems::Map,
            RobotSystems::Distances,
            RobotSystems::Plan,
            RobotSystems::Explore,
            RobotSystems::Control,
            RobotSystems::Actuate,
            RobotSystems::Record,
        )
            .chain(),
    );
}

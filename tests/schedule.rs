//! The tick schedule builds with ambiguity detection as an error (no two systems touch
//! the same data without an order) for every source in every mode; localization mode
//! never changes its map; mapping mode runs no particle filter and maps at the known
//! poses.

mod common;

use bevy_app::App;
use bevy_ecs::prelude::{IntoScheduleConfigs, ResMut};
use bevy_ecs::schedule::{LogLevel, Schedules};
use botlab::app::{StackSetup, build_app};
use botlab::core::schedule::{RobotSystems, Tick};
use botlab::core::{Mode, PoseEstimate};
use botlab::geometry::{Pose2, StampedPose};
use botlab::hardware::plugin::HardwarePlugin;
use botlab::hardware::ports::{HwEvent, Shared};
use botlab::localization::plugin::ParticleSet;
use botlab::mapping::OccupancyGrid;
use botlab::mapping::plugin::OccupancyMap;
use botlab::output::coverage::occupied_agreement;
use botlab::output::record::RunRecord;
use botlab::replay::plugin::ReplayPlugin;
use botlab::replay::stream::SensorStream;
use botlab::run::scenario::Scenario;
use botlab::run::tick_loop::step;
use botlab::scan::history::pose_at;
use botlab::sensor::{Beam, Odometry, Scan};
use botlab::sim::plugin::SimPlugin;
use botlab::sim::simulator::Simulator;
use botlab::sim::world::World as TrueWorld;
use crossbeam_channel::Sender;

fn smoke() -> Scenario {
    Scenario::load(&common::root().join("scenarios/smoke.ron")).unwrap()
}

/// The smoke scenario's stack in `mode`, seed 3, with the true world as the prior map in
/// localization mode (which needs one).
fn setup(s: &Scenario, mode: Mode) -> StackSetup {
    let mut config = s.stack.clone();
    config.mode = mode;
    StackSetup {
        config,
        start: s.start,
        start_known: true,
        seed: 3,
        prior_map: (mode == Mode::Localization).then(|| s.world_grid().unwrap()),
        task: Some(s.task.clone()),
    }
}

/// The smoke scenario's simulated robot, seed 3.
fn simulator(s: &Scenario) -> Simulator {
    Simulator::new(
        TrueWorld::from_grid(s.world_grid().unwrap()),
        s.start,
        s.robot,
        s.odometry_noise,
        s.lidar,
        3,
    )
    .unwrap()
}

/// The smoke scenario's stack in `mode` on its simulated robot.
fn sim_app(s: &Scenario, mode: Mode) -> App {
    build_app(
        &setup(s, mode),
        SimPlugin::new(simulator(s)),
        LogLevel::Error,
    )
}

/// Runs `ticks` ticks.
fn run(app: &mut App, ticks: usize) {
    for _ in 0..ticks {
        step(app);
    }
}

/// One second of a robot standing at the origin: ten 360-beam turns of a 1 m circle,
/// odometry at 20 Hz, and the pose as truth and known pose.
fn still_stream() -> SensorStream {
    let scans = (0..10)
        .map(|k| Scan {
            time_s: k as f64 * 0.1,
            beams: (0..360)
                .map(|i| Beam {
                    range_m: 1.0,
                    angle_rad: (i as f32).to_radians(),
                    dt_s: i as f32 * 0.1 / 360.0,
                })
                .collect(),
        })
        .collect();
    let times = (0..=20).map(|k| k as f64 * 0.05);
    let poses: Vec<StampedPose> = times
        .clone()
        .map(|t| StampedPose {
            t,
            pose: Pose2::default(),
        })
        .collect();
    SensorStream {
        scans,
        odometry: times
            .map(|time_s| Odometry {
                time_s,
                pose: Pose2::default(),
            })
            .collect(),
        truth: poses.clone(),
        known: poses,
        ..Default::default()
    }
}

/// The sources a stack can run on.
#[derive(Clone, Copy, Debug)]
enum Source {
    Simulator,
    Replay,
    Hardware,
}

/// An app on `source`, and the hardware channel's sender (kept so that the channel
/// stays open while the app lives).
fn app_on(source: Source, setup: &StackSetup, s: &Scenario) -> (App, Option<Sender<HwEvent>>) {
    match source {
        Source::Simulator => (
            build_app(setup, SimPlugin::new(simulator(s)), LogLevel::Error),
            None,
        ),
        Source::Replay => (
            build_app(setup, ReplayPlugin::new(still_stream()), LogLevel::Error),
            None,
        ),
        Source::Hardware => {
            let (tx, rx) = crossbeam_channel::unbounded();
            let plugin = HardwarePlugin::new(rx, Shared::default());
            (build_app(setup, plugin, LogLevel::Error), Some(tx))
        }
    }
}

/// Builds the tick schedule (where ambiguities are found).
fn build_schedule(app: &mut App) -> Result<(), String> {
    app.world_mut().resource_scope(
        |world, mut schedules: bevy_ecs::change_detection::Mut<Schedules>| {
            let schedule = schedules.get_mut(Tick).expect("tick schedule");
            schedule
                .initialize(world)
                .map(|_| ())
                .map_err(|e| e.to_string(schedule.graph(), world))
        },
    )
}

#[test]
fn tick_schedule_has_no_ambiguities_for_any_source_or_mode() {
    // Arrange: every source in every mode, ambiguities as errors.
    let s = smoke();
    let sources = [Source::Simulator, Source::Replay, Source::Hardware];
    let modes = [Mode::Slam, Mode::Localization, Mode::Mapping];
    let mut failures = Vec::new();
    let mut built = 0;
    for source in sources {
        for mode in modes {
            let case = format!("{source:?} source in {mode:?} mode");
            let (mut app, _sender) = app_on(source, &setup(&s, mode), &s);
            // The mode really is the one asked for: a particle filter outside mapping.
            let filter = app.world().get_resource::<ParticleSet>().is_some();
            if filter != (mode != Mode::Mapping) {
                failures.push(format!("{case}: particle filter present: {filter}"));
            }
            // Act.
            match build_schedule(&mut app) {
                Ok(()) => built += 1,
                Err(e) => failures.push(format!("{case}: {e}")),
            }
        }
    }
    // Assert.
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert_eq!(built, sources.len() * modes.len());
}

#[test]
fn tick_schedule_check_rejects_an_unordered_writer() {
    // The control: a second writer of the estimate in the estimator's stage, unordered
    // against it, fails the same check on every source.
    let s = smoke();
    for source in [Source::Simulator, Source::Replay, Source::Hardware] {
        let (mut app, _sender) = app_on(source, &setup(&s, Mode::Slam), &s);
        app.add_systems(
            Tick,
            (|mut e: ResMut<PoseEstimate>| e.fresh = false).in_set(RobotSystems::Estimate),
        );
        let Err(error) = build_schedule(&mut app) else {
            panic!("{source:?}: the ambiguity went unnoticed");
        };
        // It conflicts with each of the stage's two writers of the estimate (the
        // weighed mean and its scan-to-map refinement, chained after it): two pairs.
        assert!(
            error.contains("2 pairs of systems with conflicting data access"),
            "{source:?}: {error}"
        );
    }
}

#[test]
fn localization_mode_keeps_the_map_frozen() {
    // Arrange: localize on the true world's map while driving the smoke lap.
    let s = smoke();
    let grid = s.world_grid().unwrap();
    let mut app = sim_app(&s, Mode::Localization);
    // Act.
    run(&mut app, 300);
    // Assert: not one cell changed, and the robot did move.
    let map = app.world().resource::<OccupancyMap>();
    assert_eq!(map.version, 0);
    assert!(map.grid == grid, "the frozen map changed");
    let est = app.world().resource::<PoseEstimate>();
    assert!(
        est.pose.distance(&s.start) > 0.1,
        "the robot never moved: {:?}",
        est.pose
    );
}

/// The share of `world`'s wall cells within `range_m` of some point of `track` that lie
/// within one cell of an occupied cell of `map`.
fn walls_seen_and_mapped(
    world: &OccupancyGrid,
    map: &OccupancyGrid,
    track: &[StampedPose],
    range_m: f64,
) -> f64 {
    let near = OccupancyGrid {
        cells: (0..world.cells.len())
            .map(|i| {
                let (x, y) = world.geometry.center_of(world.geometry.cell_at(i));
                let seen = track
                    .iter()
                    .any(|p| (p.pose.x - x).hypot(p.pose.y - y) < range_m);
                if seen { world.cells[i] } else { 0 }
            })
            .collect(),
        ..world.clone()
    };
    occupied_agreement(&near, map)
}

#[test]
fn mapping_mode_maps_at_the_known_poses_without_a_filter() {
    // Arrange: mapping mode on the smoke lap in simulation.
    let s = smoke();
    let world = s.world_grid().unwrap();
    let mut app = sim_app(&s, Mode::Mapping);
    assert!(
        app.world().get_resource::<ParticleSet>().is_none(),
        "mapping mode built a particle filter"
    );
    // Act: 30 s.
    run(&mut app, 300);
    // Assert: still no filter.
    assert!(app.world().get_resource::<ParticleSet>().is_none());
    // The estimate at every scan is the true pose at the scan's time, though odometry
    // has drifted from it.
    let record = app.world().resource::<RunRecord>();
    assert!(
        record.estimates.len() >= 250,
        "{} scans",
        record.estimates.len()
    );
    let mut odometry_off: f64 = 0.0;
    for e in &record.estimates {
        let truth = pose_at(&record.truth, e.t).unwrap();
        assert!(
            e.pose.distance(&truth) < 1e-9 && (e.pose.theta - truth.theta).abs() < 1e-9,
            "t = {}: estimate {:?}, truth {truth:?}",
            e.t,
            e.pose
        );
        let odometry = pose_at(&record.odometry, e.t).unwrap();
        odometry_off = odometry_off.max(odometry.distance(&truth));
    }
    assert!(
        odometry_off > 0.005,
        "odometry never drifted: {odometry_off}"
    );
    assert!(
        record.truth.iter().any(|p| p.pose.distance(&s.start) > 0.3),
        "the robot never left the start"
    );
    // The map agrees with the true world: its walls are true walls, and the true walls
    // the lidar came near are in it.
    let map = &app.world().resource::<OccupancyMap>().grid;
    let precision = occupied_agreement(map, &world);
    let recall = walls_seen_and_mapped(&world, map, &record.truth, 1.5);
    assert!(precision > 0.95, "mapped walls on true walls: {precision}");
    assert!(
        recall > 0.9,
        "true walls in range that were mapped: {recall}"
    );
}

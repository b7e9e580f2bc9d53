//! The tick schedule builds with ambiguity detection as an error (no two systems touch
//! the same data without an order), and localization mode never changes its map.

mod common;

use bevy_ecs::schedule::{LogLevel, Schedules};
use botlab::app::{StackSetup, build_app};
use botlab::core::Mode;
use botlab::run::tick_loop::step;
use botlab::mapping::plugin::OccupancyMap;
use botlab::run::sim::{RunOptions, build_scenario_app};
use botlab::run::scenario::Scenario;
use botlab::core::schedule::Tick;
use botlab::sim::plugin::SimPlugin;
use botlab::sim::simulator::Simulator;
use botlab::sim::world::World as TrueWorld;

fn smoke() -> Scenario {
    Scenario::load(&common::root().join("scenarios/smoke.ron")).unwrap()
}

#[test]
fn tick_schedule_has_no_ambiguities() {
    // Arrange: the full simulated app with ambiguities as errors.
    let mut app = build_scenario_app(&smoke(), &RunOptions::default(), LogLevel::Error).unwrap();
    // Act: build the schedule.
    let world = app.world_mut();
    let result = world.resource_scope(
        |world, mut schedules: bevy_ecs::change_detection::Mut<Schedules>| {
            schedules
                .get_mut(Tick)
                .expect("tick schedule")
                .initialize(world)
                .map(|_| ())
        },
    );
    // Assert.
    assert!(result.is_ok(), "{result:?}");
}

#[test]
fn localization_mode_keeps_the_map_frozen() {
    // Arrange: localize on the true world's map while driving the smoke lap.
    let s = smoke();
    let grid = s.world_grid().unwrap();
    let sim = Simulator::new(
        TrueWorld::from_grid(grid.clone()),
        s.start,
        s.robot,
        s.odometry_noise,
        s.lidar,
        3,
    )
    .unwrap();
    let mut config = s.stack.clone();
    config.mode = Mode::Localization;
    let setup = StackSetup {
        config,
        start: s.start,
        start_known: true,
        seed: 3,
        prior_map: Some(grid.clone()),
        task: Some(s.task.clone()),
    };
    let mut app = build_app(&setup, SimPlugin::new(sim), LogLevel::Error);
    // Act.
    for _ in 0..300 {
        step(&mut app);
    }
    // Assert: not one cell changed, and the robot did move.
    let map = app.world().resource::<OccupancyMap>();
    assert_eq!(map.version, 0);
    assert!(map.grid == grid, "the frozen map changed");
    let est = app.world().resource::<botlab::core::PoseEstimate>();
    assert!(
        est.pose.distance(&s.start) > 0.1,
        "the robot never moved: {:?}",
        est.pose
    );
}

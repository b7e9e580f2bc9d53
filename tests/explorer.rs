//! Issue 3: the Dungeon Explorer, end to end in simulation: SLAM, frontier exploration
//! and RTR control from an unknown map, then home. Both arenas, three seeds each.

mod common;

use botlab::exploration::ExplorationState;
use botlab::output::report::Metrics;
use botlab::run::scenario::Scenario;
use botlab::run::sim::{RunOptions, run_scenario};

fn explore(rel: &str, seed: u64) -> Metrics {
    let scenario = Scenario::load(&common::root().join(rel)).expect("scenario loads");
    let out = common::scratch(&format!("explore_{}_{seed}", scenario.name));
    let m = run_scenario(
        &scenario,
        &RunOptions {
            out_dir: Some(out.clone()),
            seed: Some(seed),
            ..Default::default()
        },
    )
    .expect("run");
    eprintln!(
        "{} seed {seed}: {:?}, explored {:.4}, home error {:.4} m, collisions {}, sim {:.1} s, wall {:.1} s, SLAM error mean {:.4} m",
        m.name,
        m.exploration_state,
        m.explored_fraction.unwrap_or(0.0),
        m.home_error_m.unwrap_or(f64::NAN),
        m.collisions.unwrap(),
        m.sim_time_s,
        m.wall_time_s,
        m.pose_error_mean_m.unwrap()
    );
    assert!(out.join("map.png").exists());
    m
}

fn check(m: &Metrics) {
    assert_eq!(
        m.exploration_state,
        Some(ExplorationState::Completed),
        "{m:?}"
    );
    assert!(
        m.explored_fraction.unwrap() >= 0.95,
        "explored {:?}",
        m.explored_fraction
    );
    assert!(
        m.home_error_m.unwrap() <= 0.05,
        "home error {:?} m",
        m.home_error_m
    );
    assert_eq!(m.collisions, Some(0));
}

#[test]
fn dungeon_explorer_completes_and_comes_home_over_three_seeds() {
    for seed in 1..=3 {
        check(&explore("scenarios/dungeon_explorer.ron", seed));
    }
}

#[test]
fn staff_exploration_arena_completes_and_comes_home_over_three_seeds() {
    // The world is the course staff's map from ../shared/data.
    common::shared_data("botlab/maps/sweep_exploration_10mx10m_5cm.map");
    for seed in 1..=3 {
        check(&explore("scenarios/staff_exploration.ron", seed));
    }
}

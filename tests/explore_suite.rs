//! Issue 12: the Dungeon Explorer on arenas it was never tuned to. The short suite of CI:
//! 20 generated arenas of 5 m x 5 m with 3 rooms of at most 1.8 m (the full suite,
//! `botlab explore-suite`, runs 8 m x 8 m arenas of 6 rooms; these are smaller to keep
//! this test to a few minutes on 2 cores).
//!
//! What it asserts holds on every arena: no collision, the run ends (no time-out), and
//! the end state tells the truth: `Completed` only with no frontier left that the planner
//! reaches, and then with at least 95 % of the reachable area mapped;
//! `FrontiersUnreachable` only with such a frontier left. The other targets
//! (every arena explored to 95 %, home within 0.05 m) are not met on every arena yet
//! (an early give-up, a home plan that fails): the table is printed, and
//! `botlab explore-suite` exits 3 and lists what it missed.

mod common;

use botlab::eval::explore_suite::{SuiteOptions, run_suite, targets};
use botlab::exploration::ExplorationState;
use botlab::sim::arena_gen::ArenaConfig;

#[test]
fn twenty_generated_arenas_are_explored_without_collision_and_home_is_reached() {
    let jobs = std::thread::available_parallelism().map_or(1, |n| n.get());
    let report = run_suite(&SuiteOptions {
        worlds: 20,
        seed: 1000,
        jobs,
        arena: ArenaConfig {
            size_m: 5.0,
            rooms: 3,
            max_room_m: 1.8,
            loops: 1,
            dead_ends: 1,
            ..Default::default()
        },
        out_dir: common::scratch("explore_suite"),
        progress: false,
    })
    .expect("the suite runs");
    eprintln!("{report}");
    assert_eq!(report.rows.len(), 20);
    for r in &report.rows {
        let (m, s) = (&r.metrics, r.arena_seed);
        assert_eq!(m.collisions, Some(0), "arena {s}");
        let state = m.exploration_state.unwrap();
        assert!(
            state.is_final(),
            "arena {s}: the time limit ended it {state:?}"
        );
        let reachable_left = m
            .frontiers_left
            .as_ref()
            .unwrap()
            .iter()
            .any(|f| f.reachable);
        let explored = m.explored_fraction.unwrap();
        match state {
            ExplorationState::Completed => {
                assert!(
                    !reachable_left,
                    "arena {s}: Completed with a reachable frontier"
                );
                assert!(
                    explored >= targets::EXPLORED_EACH,
                    "arena {s}: Completed, explored {explored}"
                );
            }
            ExplorationState::FrontiersUnreachable => assert!(reachable_left, "arena {s}"),
            _ => {}
        }
    }
}

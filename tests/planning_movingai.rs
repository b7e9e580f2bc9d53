//! A* with the wall cost off against the Moving AI benchmark (`../shared/data/movingai`):
//! every problem's length must match the published optimal length to 1e-6.

use std::path::PathBuf;

use botlab::eval::movingai::{read_map, read_scen};
use botlab::planning::grid_search::GridSearch;

#[test]
fn astar_reproduces_every_optimal_length() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/movingai");
    assert!(
        dir.join("arena.map").is_file(),
        "data missing at {}",
        dir.display()
    );
    let mut search = GridSearch::new();
    let mut total = 0;
    for name in ["arena", "brc505d", "hrt201d", "lak303d"] {
        let map = read_map(&dir.join(format!("{name}.map"))).expect("map parses");
        let problems = read_scen(&dir.join(format!("{name}.map.scen"))).expect("scen parses");
        let space = map.passability();
        let mut worst = 0.0f64;
        for (i, p) in problems.iter().enumerate() {
            if let Some(size) = p.map_size {
                assert_eq!(
                    size,
                    (map.width, map.height),
                    "{name} problem {i}: map size"
                );
            }
            let path = search
                .search(&space, p.start, p.goal)
                .unwrap_or_else(|e| panic!("{name} problem {i}: {e}"));
            let err = (path.length_cells() - p.optimal_length).abs();
            assert!(
                err < 1e-6,
                "{name} problem {i}: {} vs optimal {}",
                path.length_cells(),
                p.optimal_length
            );
            worst = worst.max(err);
        }
        println!(
            "{name}: {} problems, worst |length - optimal| = {worst:.2e}",
            problems.len()
        );
        total += problems.len();
    }
    assert_eq!(total, 130 + 3 * 400);
}

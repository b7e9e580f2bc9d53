//! Planned paths keep the robot's radius from every obstacle cell's square along every
//! segment, not only at their vertices: every query of the course's six A* maps
//! (`../shared/data/botlab/astar`) planned at radius 0.1 m and simplified, each segment
//! sampled every 5 mm, every sample at least the radius (less 1e-9 m) from the square of
//! every cell the planner treats as an obstacle (occupied or unknown, log odds >= 0).

mod common;

use botlab::eval::course_suite::{SUITE, parse_poses};
use botlab::mapping::map_file::read_map;
use botlab::mapping::{Cell, OccupancyGrid};
use botlab::planning::astar::{AstarConfig, plan};
use botlab::planning::obstacle_distance::ObstacleDistanceGrid;
use botlab::planning::simplify::{path_is_clear, simplify};

const RADIUS_M: f64 = 0.1;
const SAMPLE_STEP_M: f64 = 0.005;

/// Distance from `p` to the nearest square of an obstacle cell (log odds >= 0) within
/// `RADIUS_M` plus two cells of `p`, or infinity when there is none that close (off-grid
/// cells are not obstacles: the planner never leaves the grid).
fn square_clearance(grid: &OccupancyGrid, p: (f64, f64)) -> f64 {
    let g = &grid.geometry;
    let res = g.meters_per_cell;
    let c = g.cell_of(p.0, p.1);
    let k = (RADIUS_M / res).ceil() as i32 + 2;
    let mut best = f64::INFINITY;
    for dy in -k..=k {
        for dx in -k..=k {
            let o = Cell::new(c.x + dx, c.y + dy);
            if grid.get(o).is_none_or(|v| v < 0) {
                continue;
            }
            let (x0, y0) = g.corner_of(o);
            let ex = (x0 - p.0).max(p.0 - (x0 + res)).max(0.0);
            let ey = (y0 - p.1).max(p.1 - (y0 + res)).max(0.0);
            best = best.min(ex.hypot(ey));
        }
    }
    best
}

/// The smallest clearance over samples every `SAMPLE_STEP_M` along the segments of
/// `points` (both ends of each segment included).
fn min_segment_clearance(grid: &OccupancyGrid, points: &[(f64, f64)]) -> (f64, (f64, f64)) {
    let mut worst = (f64::INFINITY, (0.0, 0.0));
    for w in points.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        let n = (len / SAMPLE_STEP_M).ceil().max(1.0) as usize;
        for i in 0..=n {
            let t = i as f64 / n as f64;
            let p = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
            let d = square_clearance(grid, p);
            if d < worst.0 {
                worst = (d, p);
            }
        }
    }
    worst
}

#[test]
fn every_segment_of_every_course_plan_keeps_the_radius_from_obstacle_squares() {
    let dir = common::shared_data("botlab/astar");
    let cfg = AstarConfig {
        robot_radius_m: RADIUS_M,
        ..AstarConfig::default()
    };
    let (mut planned, mut overall) = (0, f64::INFINITY);
    let mut failures = Vec::new();
    for (_, map_file, poses_file) in SUITE {
        let grid = read_map(&dir.join(map_file)).expect("map reads");
        let text = std::fs::read_to_string(dir.join(poses_file)).expect("poses read");
        let pairs = parse_poses(&text, poses_file).expect("poses parse");
        let distances = ObstacleDistanceGrid::new(&grid);
        for pair in pairs {
            let Ok(path) = plan(&distances, pair.start, pair.goal, &cfg) else {
                continue;
            };
            let w = simplify(&distances, RADIUS_M, &path);
            assert!(
                path_is_clear(&distances, RADIUS_M, &w),
                "{map_file} {pair:?}"
            );
            planned += 1;
            let (d, at) = min_segment_clearance(&grid, &w);
            println!(
                "{map_file} {:?} -> {:?}: {} waypoints, min square clearance {d:.4} m",
                pair.start,
                pair.goal,
                w.len()
            );
            overall = overall.min(d);
            if d < RADIUS_M - 1e-9 {
                failures.push(format!(
                    "{map_file} {:?} -> {:?}: {d:.4} m at {at:?}",
                    pair.start, pair.goal
                ));
            }
        }
    }
    println!("{planned} plans, smallest segment clearance {overall:.4} m");
    assert!(planned >= 10, "only {planned} queries planned");
    assert!(
        failures.is_empty(),
        "segments too close:\n{}",
        failures.join("\n")
    );
}

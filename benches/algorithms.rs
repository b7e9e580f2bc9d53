//! Criterion benches of the per-tick algorithms, on real course data where it is present
//! (`../shared/data/botlab`, see its README): `cargo bench --bench algorithms`
//! (a filter after `--` picks groups, e.g. `-- astar`).
//!
//! - `likelihood`: [`log_likelihoods`] (the default likelihood field, all threads) of one
//!   drive-square scan (the log's middle scan, ~290 beams) against the drive-square map
//!   (200 x 200 at 0.05 m), particles spread around the motion-capture pose; throughput
//!   in beams (particles x beams). Without the log: a simulated scan in a synthetic
//!   200 x 200 room, and the output says SIMULATED.
//! - `distance_grid`: the exact distance transform of a 200 x 200 map
//!   ([`distance_transform`], the sensor model's obstacles) and the planner's
//!   [`ObstacleDistanceGrid`]: built anew, updated on an unchanged map (one comparison
//!   pass), and updated after one cell changed class (a full recomputation).
//! - `astar`: [`AstarPlanner::plan`] with the default configuration (robot radius 0.1 m,
//!   wall cost on) on the course's maze (every pair of its poses file, one iteration) and
//!   on the wide map's slowest pair; skipped when the course suite is missing.
//! - `frontier`: [`find_frontiers`] and [`choose_target`] on the Dungeon Explorer map with
//!   everything beyond 2.5 m of the robot made unknown (a map part-way through
//!   exploration). Without the data: the synthetic room, said in the output.
//!
//! Each bench measures for 2 s after 0.5 s of warm-up, so the whole run takes well
//! under a minute of measurement.

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Duration;

use botlab::eval::course_suite::parse_poses;
use botlab::exploration::frontier::{FrontierConfig, choose_target, find_frontiers};
use botlab::geometry::{Pose2, interpolate_track};
use botlab::localization::particles::Particles;
use botlab::localization::sensor_model::{SensorModel, SensorModelConfig, log_likelihoods};
use botlab::mapping::distance_grid::distance_transform;
use botlab::mapping::map_file::read_map;
use botlab::mapping::{Cell, GridGeometry, OccupancyGrid};
use botlab::planning::astar::{AstarConfig, AstarPlanner};
use botlab::planning::obstacle_distance::ObstacleDistanceGrid;
use botlab::replay::stream::{ScanTiming, SensorStream};
use botlab::sensor::scan_points::ScanPoints;
use botlab::sim::lidar_sim::{LidarConfig, simulate_scan};
use botlab::sim::world::World;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// The shared course data.
fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/botlab")
}

/// A reference map, or the synthetic room when the file is missing; says which.
fn map_or_room(name: &str, bench: &str) -> OccupancyGrid {
    let path = data().join("maps").join(name);
    match read_map(&path) {
        Ok(grid) => {
            println!("{bench}: real map {}", path.display());
            grid
        }
        Err(e) => {
            println!("{bench}: SIMULATED 200 x 200 room (the map is unavailable: {e})");
            room()
        }
    }
}

/// A 10 m square room at 0.05 m (200 x 200, origin -5, -5): free inside walls one cell
/// thick, with four 1 m boxes, unknown nowhere.
fn room() -> OccupancyGrid {
    let g = GridGeometry {
        origin_x: -5.0,
        origin_y: -5.0,
        width: 200,
        height: 200,
        meters_per_cell: 0.05,
    };
    let mut grid = OccupancyGrid::new(g);
    for i in 0..g.len() {
        let c = g.cell_at(i);
        let wall = c.x == 0 || c.y == 0 || c.x == 199 || c.y == 199;
        let boxed = [40, 140].iter().any(|&b| {
            (b..b + 20).contains(&c.x) && [40, 140].iter().any(|&v| (v..v + 20).contains(&c.y))
        });
        grid.cells[i] = if wall || boxed { 100 } else { -100 };
    }
    grid
}

/// Short measurements, so the whole run takes a few minutes at most.
fn quick() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(20)
        .configure_from_args()
}

/// The likelihood's scan, pose and map: the drive-square log's middle scan at the
/// motion-capture pose, or a simulated scan in the room.
fn likelihood_workload() -> (OccupancyGrid, ScanPoints, Pose2) {
    let log = data().join("logs/drive_square_10mx10m_5cm.log");
    let map = read_map(&data().join("maps/drive_square_10mx10m_5cm.map"));
    // The log's scans lag the motion capture by ~0.1 s (see the data README).
    let timing = ScanTiming {
        time_offset_s: 0.1,
        spread_period_s: 0.0,
    };
    let real = map
        .ok()
        .zip(SensorStream::from_lcm(&log, "TRUE_POSE", &timing).ok());
    if let Some((map, stream)) = real {
        let k = stream.scans.len() / 2;
        let scan = &stream.scans[k];
        if let Some(pose) = interpolate_track(&stream.truth, scan.time_s) {
            let points = ScanPoints::new(scan, 0.15, 5.0, 1, |_| Pose2::default());
            println!(
                "likelihood: real workload: {} scan {k} of {} ({} beams kept), drive-square map",
                log.display(),
                stream.scans.len(),
                points.len()
            );
            return (map, points, pose);
        }
    }
    let grid = room();
    let world = World::from_grid(grid.clone());
    let pose = Pose2 {
        x: -1.0,
        y: 0.5,
        theta: 0.3,
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    let scan = simulate_scan(&world, &LidarConfig::default(), 0.0, |_| pose, &mut rng);
    let points = ScanPoints::new(&scan, 0.15, 5.0, 1, |_| Pose2::default());
    println!(
        "likelihood: SIMULATED workload ({} or its map missing): a simulated {}-beam scan in the 200 x 200 room",
        log.display(),
        points.len()
    );
    (grid, points, pose)
}

fn likelihood(c: &mut Criterion) {
    let (map, points, pose) = likelihood_workload();
    let model = SensorModel::build(&SensorModelConfig::default(), &map);
    let beams = points.hit.iter().filter(|&&h| h).count() as u64;
    let mut group = c.benchmark_group("likelihood");
    for n in [1_000usize, 10_000] {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(n as u64);
        let particles = Particles::around_pose(n, pose, 0.05, 0.05, &mut rng);
        let mut out = Vec::with_capacity(n);
        group.throughput(Throughput::Elements(n as u64 * beams));
        group.bench_function(format!("log_likelihoods/{n}_particles"), |b| {
            b.iter(|| {
                log_likelihoods(&model, &particles, &points, &mut out);
                black_box(&out);
            })
        });
    }
    group.finish();
}

fn distance_grid(c: &mut Criterion) {
    let grid = map_or_room("sweep_exploration_10mx10m_5cm.map", "distance_grid");
    let g = grid.geometry;
    let mut group = c.benchmark_group("distance_grid");
    group.throughput(Throughput::Elements(g.len() as u64));
    group.bench_function("distance_transform/200x200", |b| {
        b.iter(|| black_box(distance_transform(&g, |i| grid.cells[i] > 0)))
    });
    group.bench_function("obstacle_distance_new/200x200", |b| {
        b.iter(|| black_box(ObstacleDistanceGrid::new(&grid)))
    });
    let mut kept = ObstacleDistanceGrid::new(&grid);
    group.bench_function("obstacle_distance_update_unchanged/200x200", |b| {
        b.iter(|| black_box(kept.update(&grid)))
    });
    // One free cell in the middle flips to occupied and back: each update recomputes.
    let centre = g.index(Cell::new(100, 100)).expect("on the grid");
    let mut flipped = [grid.clone(), grid.clone()];
    flipped[1].cells[centre] = if grid.cells[centre] < 0 { 50 } else { -50 };
    let mut turn = 0;
    group.bench_function("obstacle_distance_update_one_cell_changed/200x200", |b| {
        b.iter(|| {
            turn ^= 1;
            black_box(kept.update(&flipped[turn]))
        })
    });
    group.finish();
}

/// A course map and its pairs, or `None` (said) when the suite is missing.
fn course_map(map: &str, poses: &str) -> Option<(OccupancyGrid, Vec<((f64, f64), (f64, f64))>)> {
    let dir = data().join("astar");
    let grid = read_map(&dir.join(map));
    let text = std::fs::read_to_string(dir.join(poses));
    match (grid, text) {
        (Ok(grid), Ok(text)) => {
            let pairs = parse_poses(&text, poses).ok()?;
            Some((grid, pairs.iter().map(|p| (p.start, p.goal)).collect()))
        }
        _ => {
            println!(
                "astar: SKIPPED {map}: the course suite is missing at {}",
                dir.display()
            );
            None
        }
    }
}

fn astar(c: &mut Criterion) {
    let cfg = AstarConfig::default();
    let mut group = c.benchmark_group("astar");
    if let Some((grid, pairs)) = course_map("maze.map", "maze_poses.txt") {
        println!("astar: course maze.map, {} pairs", pairs.len());
        let distances = ObstacleDistanceGrid::new(&grid);
        let mut planner = AstarPlanner::new();
        planner.prepare(&distances, &cfg);
        group.throughput(Throughput::Elements(pairs.len() as u64));
        group.bench_function("maze_all_pairs", |b| {
            b.iter(|| {
                for &(s, t) in &pairs {
                    black_box(planner.plan(&distances, s, t, &cfg).ok());
                }
            })
        });
    }
    if let Some((grid, _)) = course_map("wide.map", "wide_poses.txt") {
        // The suite's slowest query: across the 0.5 m gap, 10 m end to end.
        let distances = ObstacleDistanceGrid::new(&grid);
        let mut planner = AstarPlanner::new();
        planner.prepare(&distances, &cfg);
        group.throughput(Throughput::Elements(1));
        group.bench_function("wide_through_gap", |b| {
            b.iter(|| black_box(planner.plan(&distances, (0.0, -5.0), (0.0, 5.0), &cfg).ok()))
        });
    }
    group.finish();
}

fn frontier(c: &mut Criterion) {
    let mut grid = map_or_room("sweep_exploration_10mx10m_5cm.map", "frontier");
    let g = grid.geometry;
    // Part-way through exploration: only what lies within 2.5 m of the robot is known.
    let robot = ObstacleDistanceGrid::new(&grid)
        .nearest_traversable((0.0, 0.0), 0.1, 2.0)
        .map(|cell| g.center_of(cell))
        .unwrap_or((0.0, 0.0));
    for i in 0..g.len() {
        let (x, y) = g.center_of(g.cell_at(i));
        if (x - robot.0).hypot(y - robot.1) > 2.5 {
            grid.cells[i] = 0;
        }
    }
    let cfg = FrontierConfig::default();
    let astar = AstarConfig::default();
    let distances = ObstacleDistanceGrid::new(&grid);
    let frontiers = find_frontiers(&grid, cfg.min_length_m);
    let target = choose_target(&distances, &frontiers, robot, &astar, &cfg, &[]);
    println!(
        "frontier: robot at ({:.2}, {:.2}), {} frontiers, target {:?}",
        robot.0,
        robot.1,
        frontiers.len(),
        target.map(|t| t.goal)
    );
    let mut group = c.benchmark_group("frontier");
    group.bench_function("find_frontiers/200x200", |b| {
        b.iter(|| black_box(find_frontiers(&grid, cfg.min_length_m)))
    });
    group.bench_function("choose_target/200x200", |b| {
        b.iter(|| black_box(choose_target(&distances, &frontiers, robot, &astar, &cfg, &[]).ok()))
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = quick();
    targets = likelihood, distance_grid, astar, frontier
}
criterion_main!(benches);

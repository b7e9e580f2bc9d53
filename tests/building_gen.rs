//! Issue 21: the generated buildings (`sim::building_gen`), checked on the grid the
//! simulator sees, over 200 seeds of 6 to 20 m: every room reached by the robot's disc
//! through the doors, the doors' free widths within the bounds asked, no item in a
//! doorway, the building closed and turned within its bound, one seed one grid; and the
//! kind in a scenario file, in a world larger than the stack's map.

mod common;

use botlab::mapping::OccupancyGrid;
use botlab::output::coverage::reachable_area;
use botlab::run::scenario::Scenario;
use botlab::run::sim::{RunOptions, run_scenario};
use botlab::sim::arena_gen::{ArenaConfig, ArenaKind, generate};
use botlab::sim::building_config::BuildingConfig;
use botlab::sim::building_gen::{BuildingPlan, Door, generate_building};

/// The MBot's radius, m.
const ROBOT_RADIUS_M: f64 = 0.1;

fn building(seed: u64, size_m: f64) -> ArenaConfig {
    ArenaConfig {
        kind: ArenaKind::Building,
        seed,
        size_m,
        ..Default::default()
    }
}

/// Seed `k`'s size: 6 to 20 m, spread over the seeds.
fn size_of(k: u64) -> f64 {
    6.0 + 14.0 * (k % 29) as f64 / 28.0
}

fn is_wall(grid: &OccupancyGrid, i: usize) -> bool {
    grid.cells[i] > 0
}

/// The door's free width on the grid: the least distance between the wall cells (as
/// squares) on its two sides, within its partition's thickness and a little past its
/// ends.
fn free_width(grid: &OccupancyGrid, d: &Door) -> f64 {
    let g = grid.geometry;
    let res = g.meters_per_cell;
    let n = (-d.along.1, d.along.0);
    let reach = d.width_m / 2.0 + 0.25;
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let lo = g.cell_of(d.centre.0 - reach, d.centre.1 - reach);
    let hi = g.cell_of(d.centre.0 + reach, d.centre.1 + reach);
    for y in lo.y..=hi.y {
        for x in lo.x..=hi.x {
            let c = botlab::mapping::Cell::new(x, y);
            if g.index(c).is_none_or(|i| !is_wall(grid, i)) {
                continue;
            }
            let p = g.center_of(c);
            let (dx, dy) = (p.0 - d.centre.0, p.1 - d.centre.1);
            let (u, v) = (dx * d.along.0 + dy * d.along.1, dx * n.0 + dy * n.1);
            if v.abs() <= d.wall_half_m + res && u.abs() <= reach {
                if u < 0.0 { &mut a } else { &mut b }.push(p);
            }
        }
    }
    assert!(
        !a.is_empty() && !b.is_empty(),
        "door {d:?}: no wall beside it"
    );
    let mut least = f64::INFINITY;
    for p in &a {
        for q in &b {
            let dx = ((p.0 - q.0).abs() - res).max(0.0);
            let dy = ((p.1 - q.1).abs() - res).max(0.0);
            least = least.min(dx.hypot(dy));
        }
    }
    least
}

/// Whether the reachable cell mask holds the cell of `p`.
fn reached(grid: &OccupancyGrid, reach: &[bool], p: (f64, f64)) -> bool {
    let g = grid.geometry;
    g.index(g.cell_of(p.0, p.1)).is_some_and(|i| reach[i])
}

/// Checks one building on its grid; returns its plan and its doors' free widths on the
/// grid.
fn check(seed: u64, size_m: f64) -> (BuildingPlan, Vec<f64>) {
    let b = BuildingConfig::default();
    let arena =
        generate_building(seed, size_m, 0.05, &b).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
    let plan = arena.plan.clone();
    let (grid, g) = (&arena.grid, arena.grid.geometry);
    let res = g.meters_per_cell;
    let at = format!("seed {seed} ({size_m:.1} m)");

    // Turned within the bound, and every wall cell inside the building so turned.
    assert!(
        plan.turn_rad.abs() <= b.max_turn_deg.to_radians() + 1e-12,
        "{at}: turned {} deg",
        plan.turn_rad.to_degrees()
    );
    let (s, c) = plan.turn_rad.sin_cos();
    let (hx, hy) = (plan.sides_m.0 / 2.0, plan.sides_m.1 / 2.0);
    assert!(
        (hx.max(hy) - size_m / 2.0).abs() < 1e-9,
        "{at}: sides {:?}",
        plan.sides_m
    );
    let mut wall_cells = 0;
    for i in (0..g.len()).filter(|&i| is_wall(grid, i)) {
        let p = g.center_of(g.cell_at(i));
        let (u, v) = (c * p.0 + s * p.1, -s * p.0 + c * p.1);
        let outer = 3.0 * res + res * std::f64::consts::SQRT_2;
        assert!(
            u.abs() <= hx + outer && v.abs() <= hy + outer,
            "{at}: a wall cell at {p:?} lies outside the building"
        );
        wall_cells += 1;
    }
    assert!(wall_cells > 0);

    // Closed, and every room reached by the robot's disc from the start.
    let reach = reachable_area(grid, &arena.start, ROBOT_RADIUS_M);
    let border = 4;
    for i in (0..g.len()).filter(|&i| reach[i]) {
        let cell = g.cell_at(i);
        assert!(
            cell.x > border
                && cell.y > border
                && cell.x < g.width as i32 - 1 - border
                && cell.y < g.height as i32 - 1 - border,
            "{at}: open to the grid's edge at {cell:?}"
        );
    }
    assert_eq!(arena.rooms.len(), plan.partitions + 1, "{at}");
    for &(x, y) in &arena.rooms {
        let near = (0..g.len()).any(|i| {
            let p = g.center_of(g.cell_at(i));
            reach[i] && (p.0 - x).hypot(p.1 - y) < 0.4
        });
        assert!(near, "{at}: the room at ({x:.2}, {y:.2}) is not reached");
    }

    // Doors: their free widths on the grid within the bounds, and the robot drives
    // straight through each (no post or partition stands in it).
    assert!(plan.doors.len() >= plan.partitions, "{at}");
    let mut widths = Vec::new();
    for d in &plan.doors {
        let w = free_width(grid, d);
        widths.push(w);
        assert!(
            w >= b.min_door_m - 1e-9 && w <= b.max_door_m + 1e-9 && w >= d.width_m - 1e-9,
            "{at}: door at {:?} drawn {:.3} m is {w:.3} m free on the grid",
            d.centre,
            d.width_m
        );
        let n = (-d.along.1, d.along.0);
        for k in -6..=6 {
            let t = 0.05 * f64::from(k);
            let p = (d.centre.0 + t * n.0, d.centre.1 + t * n.1);
            assert!(
                reached(grid, &reach, p),
                "{at}: the door at {:?} is closed {t:.2} m across it",
                d.centre
            );
        }
    }
    (plan, widths)
}

#[test]
fn two_hundred_buildings_are_closed_and_every_room_is_reached_through_doors_in_bounds() {
    let (mut doors, mut posts, mut free, mut two_door) = (0, 0, 0, 0);
    let (mut turns, mut on_grid) = (Vec::new(), Vec::new());
    for k in 0..200 {
        let (plan, grid_widths) = check(k, size_of(k));
        on_grid.extend(grid_widths);
        doors += plan.doors.len();
        posts += plan.posts.len();
        free += plan.free_partitions.len();
        two_door += usize::from(plan.doors.len() > plan.partitions);
        turns.push(plan.turn_rad.to_degrees().abs());
    }
    let (least, most) = on_grid
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), w| (a.min(*w), b.max(*w)));
    eprintln!("doors on the grid: {least:.3} to {most:.3} m free");
    // The buildings vary: doors near both bounds, posts and partitions placed, turns
    // over the whole range.
    let (narrow, wide) = (
        on_grid.iter().filter(|w| **w < 0.5).count(),
        on_grid.iter().filter(|w| **w > 0.7).count(),
    );
    let (straight, steep) = (
        turns.iter().filter(|t| **t < 10.0).count(),
        turns.iter().filter(|t| **t > 35.0).count(),
    );
    eprintln!(
        "{doors} doors ({narrow} under 0.5 m, {wide} over 0.7 m), {two_door} buildings with a two-door partition, {posts} posts, {free} free partitions; turns: {straight} under 10 deg, {steep} over 35 deg"
    );
    assert!(narrow > 20 && wide > 20, "{narrow} narrow, {wide} wide");
    assert!(
        two_door > 20 && posts > 400 && free > 100,
        "{two_door} {posts} {free}"
    );
    assert!(straight > 10 && steep > 10, "{straight} {steep}");
}

#[test]
fn one_seed_one_building_and_the_turn_keeps_its_bound() {
    for k in [0, 7, 123] {
        let (a, b) = (
            generate(&building(k, 12.0)).unwrap(),
            generate(&building(k, 12.0)).unwrap(),
        );
        assert_eq!(a.grid.cells, b.grid.cells, "seed {k}");
        assert_eq!(a.grid.geometry, b.grid.geometry, "seed {k}");
        assert_eq!(a.start, b.start, "seed {k}");
    }
    let (a, b) = (
        generate(&building(1, 12.0)).unwrap(),
        generate(&building(2, 12.0)).unwrap(),
    );
    assert_ne!(a.grid.cells, b.grid.cells);
    for k in 0..30 {
        let cfg = ArenaConfig {
            building: BuildingConfig {
                max_turn_deg: 10.0,
                ..Default::default()
            },
            ..building(k, 8.0)
        };
        let a = generate(&cfg).unwrap();
        assert!(a.turn_rad.abs() <= 10f64.to_radians(), "seed {k}");
    }
}

#[test]
fn bad_building_values_are_named() {
    let named = |cfg: ArenaConfig, name: &str| {
        let e = generate(&cfg).unwrap_err();
        assert!(e.contains(name), "{name}: {e}");
    };
    let with = |b: BuildingConfig| ArenaConfig {
        building: b,
        ..building(1, 10.0)
    };
    let d = BuildingConfig::default();
    named(
        with(BuildingConfig {
            min_door_m: 0.0,
            ..d
        }),
        "building.min_door_m",
    );
    named(
        with(BuildingConfig {
            max_door_m: 0.4,
            ..d
        }),
        "building.max_door_m",
    );
    named(
        with(BuildingConfig {
            max_turn_deg: 60.0,
            ..d
        }),
        "building.max_turn_deg",
    );
    named(
        with(BuildingConfig {
            split_probability: 1.5,
            ..d
        }),
        "building.split_probability",
    );
    named(
        with(BuildingConfig {
            min_room_m: 0.9,
            ..d
        }),
        "building.min_room_m",
    );
    named(
        with(BuildingConfig {
            max_room_m: 3.0,
            ..d
        }),
        "building.max_room_m",
    );
    named(
        with(BuildingConfig {
            max_post_m: f64::NAN,
            ..d
        }),
        "building.max_post_m",
    );
    named(building(1, f64::INFINITY), "size_m");
    named(building(1, 1.0), "size_m");
    // The fields of the other kind are refused, not silently ignored.
    named(
        ArenaConfig {
            rooms: 3,
            ..building(1, 10.0)
        },
        "rooms",
    );
    named(
        ArenaConfig {
            kind: ArenaKind::Maze,
            ..with(BuildingConfig {
                max_door_m: 0.9,
                ..d
            })
        },
        "building",
    );
}

#[test]
fn a_scenario_file_runs_a_building_larger_than_the_stacks_map() {
    let text = r#"(
        name: "building_12m",
        world: Generated((kind: Building, seed: 7, size_m: 12.0)),
        start: (x: 0.0, y: 0.0, theta: 0.0),
        task: Explore,
        duration_s: 60.0,
        seed: 1,
    )"#;
    // The start must lie inside the building: the error gives the building's own.
    let arena = generate(&building(7, 12.0)).unwrap();
    let g = arena.grid.geometry;
    let with_start = |x: f64, y: f64, theta: f64| {
        text.replace(
            "start: (x: 0.0, y: 0.0, theta: 0.0)",
            &format!("start: (x: {x}, y: {y}, theta: {theta})"),
        )
    };
    for (x, y) in [(30.0, 30.0), (g.origin_x + 0.3, g.origin_y + 0.3)] {
        let e = match Scenario::parse(&with_start(x, y, 0.0), "building_12m.ron", common::root()) {
            Ok(_) => panic!("the start ({x}, {y}) outside the building was taken"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains("start") && e.contains("its own start"), "{e}");
    }
    let text = with_start(arena.start.x, arena.start.y, arena.start.theta);
    let scenario = Scenario::parse(&text, "building_12m.ron", common::root()).expect("parses");
    assert!(scenario.world_grid().unwrap().geometry.width as f64 * 0.05 > 12.0);
    let bad = text.replace("size_m: 12.0", "size_m: 12.0, building: (door_m: 0.5)");
    let e = Scenario::parse(&bad, "bad.ron", common::root())
        .unwrap_err()
        .to_string();
    assert!(e.contains("door_m"), "{e}");
    let m = run_scenario(
        &scenario,
        &RunOptions {
            out_dir: Some(common::scratch("building_12m")),
            ..Default::default()
        },
    )
    .expect("the run ends");
    assert_eq!(m.collisions, Some(0));
    assert!(m.sim_time_s > 59.0, "ran {} s", m.sim_time_s);
}

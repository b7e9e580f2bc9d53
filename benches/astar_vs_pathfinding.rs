//! Our A* against the `pathfinding` crate's, side by side in one run, and the slowest
//! query of the course A* suite. `cargo bench --bench astar_vs_pathfinding`.
//!
//! Moving AI (`../shared/data/movingai`, every scenario of the four maps): our
//! [`GridSearch`] (the planner's core with the wall cost off) and
//! `pathfinding::prelude::astar` plan every problem on the same [`PassabilityGrid`] with
//! the same moves (8-connected, no corner cutting), the same fixed-point integer costs
//! ([`STRAIGHT`], [`DIAGONAL`]) and the same octile heuristic. Every cost must agree
//! between the two and with the published optimal length (to 1e-6); any disagreement is
//! printed and the bench exits non-zero. Timing: the whole scenario file of a map per
//! planner, alternating which planner goes first, [`REPEATS`] times; the median total per
//! map and planner is reported, and the ratio is `pathfinding / ours` (above 1: ours is
//! faster). Building the grid (and its components) is outside the clock for both.
//!
//! Course suite (`../shared/data/botlab/astar`): as `botlab astar-test --repeats
//! COURSE_REPEATS`, with and without the wall cost; prints the slowest query by its median
//! call time and the slowest single call, against the 1 ms goal of issue 5.
//!
//! Missing data is said and skipped (exit 0), so the bench runs anywhere.

use std::hint::black_box;
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

use botlab::eval::course_suite::{SuiteOptions, run_suite_with};
use botlab::eval::movingai::{Problem, read_map, read_scen};
use botlab::mapping::Cell;
use botlab::planning::astar::AstarConfig;
use botlab::planning::grid_search::GridSearch;
use botlab::planning::passability::{DIAGONAL, MOVES, PassabilityGrid, STRAIGHT};
use pathfinding::prelude::astar;

/// Timed passes over each map's scenarios per planner.
const REPEATS: usize = 7;
/// Timed calls per course pair.
const COURSE_REPEATS: usize = 20;
/// The Moving AI maps with their scenario files (`NAME.map`, `NAME.map.scen`).
const MAPS: [&str; 4] = ["arena", "brc505d", "hrt201d", "lak303d"];

/// Octile distance in fixed point, the heuristic both planners use.
fn octile(w: usize, a: usize, b: usize) -> u64 {
    let dx = (a % w).abs_diff(b % w) as u64;
    let dy = (a / w).abs_diff(b / w) as u64;
    DIAGONAL * dx.min(dy) + STRAIGHT * dx.abs_diff(dy)
}

/// The `pathfinding` crate's A* on the same grid, moves and costs; nodes are row-major
/// indices. The successors are an iterator, so no allocation per expansion.
fn pathfinding_cost(space: &PassabilityGrid, start: Cell, goal: Cell) -> Option<u64> {
    let w = space.width();
    let s = space.index_of(start.x.into(), start.y.into())?;
    let t = space.index_of(goal.x.into(), goal.y.into())?;
    let successors = |&i: &usize| {
        let (x, y) = ((i % w) as i64, (i / w) as i64);
        MOVES.iter().enumerate().filter_map(move |(k, &(dx, dy))| {
            let (nx, ny) = (x + dx, y + dy);
            let diagonal = k >= 4;
            let open = space.is_passable_xy(nx, ny)
                && (!diagonal || (space.is_passable_xy(nx, y) && space.is_passable_xy(x, ny)));
            open.then(|| {
                let step = if diagonal { DIAGONAL } else { STRAIGHT };
                (ny as usize * w + nx as usize, step)
            })
        })
    };
    let (path, cost) = astar(&s, successors, |&i| octile(w, i, t), |&i| i == t)?;
    black_box(path);
    Some(cost)
}

/// Our search's cost of a problem in the same fixed point.
fn our_cost(search: &mut GridSearch, space: &PassabilityGrid, p: &Problem) -> Option<u64> {
    let path = search.search(space, p.start, p.goal).ok()?;
    let cost = path.straight_steps as u64 * STRAIGHT + path.diagonal_steps as u64 * DIAGONAL;
    black_box(path);
    Some(cost)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// One map's figures.
struct MapRun {
    name: &'static str,
    problems: usize,
    agreed: usize,
    ours_ms: f64,
    theirs_ms: f64,
}

/// Checks and times one Moving AI map; disagreements are printed and counted out.
fn run_map(dir: &Path, name: &'static str) -> Result<MapRun, String> {
    let map = read_map(&dir.join(format!("{name}.map"))).map_err(|e| e.to_string())?;
    let problems = read_scen(&dir.join(format!("{name}.map.scen"))).map_err(|e| e.to_string())?;
    let space = map.passability();
    let mut search = GridSearch::new();
    search.reserve(map.width * map.height);
    let mut agreed = 0;
    for (i, p) in problems.iter().enumerate() {
        let ours = our_cost(&mut search, &space, p);
        let theirs = pathfinding_cost(&space, p.start, p.goal);
        let length = ours.map(|c| c as f64 / STRAIGHT as f64);
        let optimal = length.is_some_and(|l| (l - p.optimal_length).abs() < 1e-6);
        if ours.is_some() && ours == theirs && optimal {
            agreed += 1;
        } else {
            println!(
                "DISAGREE {name} problem {i}: {:?} -> {:?}: ours {ours:?} ({length:?} cells), \
                 pathfinding {theirs:?}, optimal {}",
                p.start, p.goal, p.optimal_length
            );
        }
    }
    let (mut ours_ms, mut theirs_ms) = (Vec::new(), Vec::new());
    for rep in 0..REPEATS {
        let mut time_ours = || {
            let clock = Instant::now();
            for p in &problems {
                black_box(our_cost(&mut search, &space, p));
            }
            ours_ms.push(clock.elapsed().as_secs_f64() * 1e3);
        };
        let mut time_theirs = || {
            let clock = Instant::now();
            for p in &problems {
                black_box(pathfinding_cost(&space, p.start, p.goal));
            }
            theirs_ms.push(clock.elapsed().as_secs_f64() * 1e3);
        };
        // Alternate who goes first, so neither always runs on a warmer cache.
        if rep % 2 == 0 {
            time_ours();
            time_theirs();
        } else {
            time_theirs();
            time_ours();
        }
    }
    Ok(MapRun {
        name,
        problems: problems.len(),
        agreed,
        ours_ms: median(ours_ms),
        theirs_ms: median(theirs_ms),
    })
}

/// The Moving AI comparison; false when a cost disagreed or a file failed.
fn moving_ai(dir: &Path) -> bool {
    println!(
        "Moving AI: {} ({} timed passes per map and planner, medians; same grid, moves, \
         integer costs and heuristic)",
        dir.display(),
        REPEATS
    );
    println!(
        "{:<10} {:>9} {:>8} {:>11} {:>15} {:>7}",
        "map", "problems", "agree", "ours ms", "pathfinding ms", "ratio"
    );
    let mut runs = Vec::new();
    for name in MAPS {
        match run_map(dir, name) {
            Ok(r) => {
                println!(
                    "{:<10} {:>9} {:>8} {:>11.2} {:>15.2} {:>6.2}x",
                    r.name,
                    r.problems,
                    r.agreed,
                    r.ours_ms,
                    r.theirs_ms,
                    r.theirs_ms / r.ours_ms
                );
                runs.push(r);
            }
            Err(e) => {
                println!("ERROR {name}: {e}");
                return false;
            }
        }
    }
    let problems: usize = runs.iter().map(|r| r.problems).sum();
    let agreed: usize = runs.iter().map(|r| r.agreed).sum();
    let ours: f64 = runs.iter().map(|r| r.ours_ms).sum();
    let theirs: f64 = runs.iter().map(|r| r.theirs_ms).sum();
    println!(
        "{:<10} {:>9} {:>8} {:>11.2} {:>15.2} {:>6.2}x",
        "total",
        problems,
        agreed,
        ours,
        theirs,
        theirs / ours
    );
    println!(
        "costs agree on {agreed} of {problems} problems (ours = pathfinding = optimal length); \
         ours is {:.2}x {} than pathfinding",
        if theirs >= ours {
            theirs / ours
        } else {
            ours / theirs
        },
        if theirs >= ours { "faster" } else { "SLOWER" }
    );
    agreed == problems
}

/// The course suite's slowest query, with and without the wall cost.
fn course(dir: &Path) -> bool {
    println!(
        "\nCourse A* suite: {} (each pair timed {COURSE_REPEATS}x: plan + simplify, as \
         `botlab astar-test --repeats {COURSE_REPEATS}`)",
        dir.display()
    );
    for (label, astar) in [
        ("default (wall cost on)", AstarConfig::default()),
        (
            "exact (wall cost off)",
            AstarConfig {
                wall_cost: None,
                ..AstarConfig::default()
            },
        ),
    ] {
        let opts = SuiteOptions {
            repeats: COURSE_REPEATS,
            astar,
        };
        let report = match run_suite_with(dir, &opts) {
            Ok(r) => r,
            Err(e) => {
                println!("ERROR: {e}");
                return false;
            }
        };
        let calls: usize = report
            .maps
            .iter()
            .flat_map(|m| &m.pairs)
            .map(|p| p.times_us.len())
            .sum();
        println!(
            "{label}: {} ({calls} calls)",
            if report.passed() {
                "all 6 maps pass"
            } else {
                "FAILED"
            }
        );
        if let Some(s) = report.slowest() {
            println!("  {s}");
            println!(
                "  slowest query {} the 1 ms goal",
                if s.median_us <= 1000.0 {
                    "is within"
                } else {
                    "EXCEEDS"
                }
            );
        }
        if !report.passed() {
            return false;
        }
    }
    true
}

fn main() -> ExitCode {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    let mut ok = true;
    let movingai = data.join("movingai");
    if movingai.join("arena.map").is_file() {
        ok &= moving_ai(&movingai);
    } else {
        println!(
            "SKIPPED Moving AI: data missing at {} (see ../shared/data/README.md)",
            movingai.display()
        );
    }
    let suite = data.join("botlab/astar");
    if suite.join("empty.map").is_file() {
        ok &= course(&suite);
    } else {
        println!("SKIPPED course suite: data missing at {}", suite.display());
    }
    if ok {
        ExitCode::SUCCESS
    } else {
        println!("FAILED: see the lines above");
        ExitCode::FAILURE
    }
}

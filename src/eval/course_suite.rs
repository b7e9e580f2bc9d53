//! The ROB 550 botlab A* test suite (`astar_test.cpp`) as a library benchmark: six maps,
//! their start/goal pairs, the course's judging rule, and per-call timings.
//!
//! Judging, as the course test does it (see `shared/data/README.md`, "A* test suite"):
//! a path is *found* when it has more than one pose and its last pose lies in the goal's
//! cell; a found path is *valid* when, for each pose, every cell `(x + dx, y + dy)` with
//! `sqrt(dx^2 + dy^2) * res <= 0.1 m` has log odds `<= 0` (cells off the grid count as
//! free, as the course's `logOdds` returns 0 there); a pair is *correct* when
//! `(found && valid && should_exist) || (!found && !should_exist)`, and a map passes when
//! all its pairs are. Validity is checked on every pose of the full cell path, a superset
//! of the cells of the simplified waypoints.
//!
//! Timing: like the course's `setMap`, building the distance grid and the planner's
//! passability cache happens before the clock starts; each timed call is one
//! [`AstarPlanner::plan`] plus [`simplify`], measured with `std::time::Instant` (a
//! benchmark tool, not an algorithm), reported in µs as min/mean/max/median/std
//! (population) separately for calls that returned a path and calls that did not.

use std::path::{Path, PathBuf};
use std::time::Instant;

use super::course_report::{MapReport, PairOutcome, SuiteReport};
use crate::mapping::map_file::{MapFileError, read_map};
use crate::mapping::{Cell, OccupancyGrid};
use crate::planning::astar::{AstarConfig, AstarPlanner};
use crate::planning::obstacle_distance::ObstacleDistanceGrid;
use crate::planning::simplify::simplify;

/// The course's robot radius for judging, metres.
pub const JUDGE_RADIUS_M: f64 = 0.1;

/// The six tests: (course test name, map file, poses file).
pub const SUITE: [(&str, &str, &str); 6] = [
    ("test_empty_grid", "empty.map", "empty_poses.txt"),
    ("test_filled_grid", "filled.map", "filled_poses.txt"),
    (
        "test_narrow_constriction_grid",
        "narrow.map",
        "narrow_poses.txt",
    ),
    ("test_wide_constriction_grid", "wide.map", "wide_poses.txt"),
    // The template's convex_poses.txt has a 4-field record; forks use the fixed file.
    ("test_convex_grid", "convex.map", "convex_poses_fixed.txt"),
    ("test_maze_grid", "maze.map", "maze_poses.txt"),
];

/// Why the suite could not run.
#[derive(Debug, thiserror::Error)]
pub enum SuiteError {
    /// A map file could not be read.
    #[error(transparent)]
    Map(#[from] MapFileError),
    /// A poses file could not be read.
    #[error("{}: {err}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        err: std::io::Error,
    },
    /// A poses file is malformed.
    #[error("{file}: record {record} (line {line}): {problem}")]
    Poses {
        /// The file name.
        file: String,
        /// 1-based record number (0 for the count line).
        record: usize,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        problem: String,
    },
}

/// One start/goal pair of a poses file (world metres; headings are 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PosePair {
    /// Start position.
    pub start: (f64, f64),
    /// Goal position.
    pub goal: (f64, f64),
    /// Whether the course expects a path.
    pub should_exist: bool,
}

/// Parses a `*_poses.txt`: a count N, then N lines `start_x start_y goal_x goal_y
/// should_exist`. `file` names it in errors.
///
/// # Errors
/// [`SuiteError::Poses`] naming the record and line of the first malformed record, a
/// missing record, or a record beyond the count.
pub fn parse_poses(text: &str, file: &str) -> Result<Vec<PosePair>, SuiteError> {
    let err = |record, line, problem: String| SuiteError::Poses {
        file: file.into(),
        record,
        line,
        problem,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l))
        .filter(|(_, l)| !l.trim().is_empty());
    let (count_line, count) = lines
        .next()
        .ok_or_else(|| err(0, 1, "missing the record count".into()))?;
    let n: usize = count.trim().parse().map_err(|_| {
        err(
            0,
            count_line,
            format!("count `{}` is not a number", count.trim()),
        )
    })?;
    // Not `with_capacity(n)`: the count is the file's claim, each record is a line.
    let mut pairs = Vec::with_capacity(n.min(text.len()));
    for (line, text) in lines {
        let record = pairs.len() + 1;
        if record > n {
            return Err(err(
                record,
                line,
                format!("more records than the count {n}"),
            ));
        }
        let fields: Vec<&str> = text.split_whitespace().collect();
        if fields.len() != 5 {
            let problem = format!(
                "expected 5 fields `start_x start_y goal_x goal_y should_exist`, found {}",
                fields.len()
            );
            return Err(err(record, line, problem));
        }
        let mut v = [0.0; 4];
        for (slot, f) in v.iter_mut().zip(&fields) {
            *slot = f
                .parse()
                .map_err(|_| err(record, line, format!("`{f}` is not a number")))?;
        }
        let should_exist = match fields[4] {
            "0" => false,
            "1" => true,
            other => {
                return Err(err(
                    record,
                    line,
                    format!("should_exist `{other}` is not 0 or 1"),
                ));
            }
        };
        pairs.push(PosePair {
            start: (v[0], v[1]),
            goal: (v[2], v[3]),
            should_exist,
        });
    }
    if pairs.len() < n {
        return Err(err(
            pairs.len() + 1,
            text.lines().count(),
            format!("missing: the count is {n}"),
        ));
    }
    Ok(pairs)
}

/// The course's safety check of one pose: no occupied cell within [`JUDGE_RADIUS_M`].
fn pose_is_safe(grid: &OccupancyGrid, p: (f64, f64)) -> bool {
    let g = &grid.geometry;
    let c = g.cell_of(p.0, p.1);
    let k = (JUDGE_RADIUS_M / g.meters_per_cell).ceil() as i32;
    (-k..=k).all(|dy| {
        (-k..=k).all(|dx| {
            let inside = f64::from(dx * dx + dy * dy).sqrt() * g.meters_per_cell <= JUDGE_RADIUS_M;
            !inside
                || grid
                    .get(Cell::new(c.x + dx, c.y + dy))
                    .is_none_or(|v| v <= 0)
        })
    })
}

/// How to run the suite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SuiteOptions {
    /// Timed calls per pair (the course's `--num-repeats`). Default 1.
    pub repeats: usize,
    /// The planner's configuration. Default [`AstarConfig::default`] (radius 0.1 m).
    pub astar: AstarConfig,
}

impl Default for SuiteOptions {
    fn default() -> Self {
        Self {
            repeats: 1,
            astar: AstarConfig::default(),
        }
    }
}

/// Runs and judges every pair on one map.
pub fn run_map(
    name: &str,
    grid: &OccupancyGrid,
    pairs: &[PosePair],
    opts: &SuiteOptions,
) -> MapReport {
    let distances = ObstacleDistanceGrid::new(grid);
    let mut planner = AstarPlanner::new();
    planner.prepare(&distances, &opts.astar);
    let g = &grid.geometry;
    let pairs = pairs
        .iter()
        .map(|&pair| {
            let mut times_us = Vec::with_capacity(opts.repeats.max(1));
            let mut timed_call = || {
                let clock = Instant::now();
                let r = planner
                    .plan(&distances, pair.start, pair.goal, &opts.astar)
                    .map(|path| {
                        let w = simplify(&distances, opts.astar.robot_radius_m, &path);
                        (path, w.len())
                    });
                times_us.push(clock.elapsed().as_secs_f64() * 1e6);
                r
            };
            let mut result = timed_call();
            for _ in 1..opts.repeats {
                result = timed_call();
            }
            let poses = result
                .as_ref()
                .map(|(p, _)| p.waypoints.as_slice())
                .unwrap_or(&[]);
            let found = poses.len() > 1
                && poses
                    .last()
                    .is_some_and(|e| g.cell_of(e.0, e.1) == g.cell_of(pair.goal.0, pair.goal.1));
            let valid = found && poses.iter().all(|&p| pose_is_safe(grid, p));
            PairOutcome {
                pair,
                found,
                valid,
                correct: (found && valid && pair.should_exist) || (!found && !pair.should_exist),
                no_path: result.as_ref().err().map(|e| e.reason),
                expanded: result.as_ref().map_or(0, |(p, _)| p.expanded),
                waypoints: result.as_ref().map_or(0, |(_, w)| *w),
                times_us,
            }
        })
        .collect();
    MapReport {
        name: name.into(),
        pairs,
    }
}

/// Runs the six course maps of `dir` (the course's `data/astar`) with default options.
///
/// # Errors
/// [`SuiteError`] when a map or poses file is missing or malformed.
pub fn run_suite(dir: &Path) -> Result<SuiteReport, SuiteError> {
    run_suite_with(dir, &SuiteOptions::default())
}

/// Runs the six course maps of `dir` with `opts`.
///
/// # Errors
/// [`SuiteError`] when a map or poses file is missing or malformed.
pub fn run_suite_with(dir: &Path, opts: &SuiteOptions) -> Result<SuiteReport, SuiteError> {
    let mut maps = Vec::with_capacity(SUITE.len());
    for (name, map_file, poses_file) in SUITE {
        let grid = read_map(&dir.join(map_file))?;
        let path = dir.join(poses_file);
        let text = crate::core::text_file::read_to_string(&path).map_err(|err| SuiteError::Io {
            path: path.clone(),
            err,
        })?;
        let pairs = parse_poses(&text, &path.display().to_string())?;
        maps.push(run_map(name, &grid, &pairs, opts));
    }
    Ok(SuiteReport { maps })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{geometry, grid_from_rows, room_rows};
    use crate::planning::astar::NoPathReason;

    #[test]
    fn poses_parse_and_name_the_bad_record() {
        let good = parse_poses("2\n0 0 0 1 1\n-0.5 2 3 -4 0\n", "ok.txt").unwrap();
        assert_eq!(
            good[1],
            PosePair {
                start: (-0.5, 2.0),
                goal: (3.0, -4.0),
                should_exist: false
            }
        );
        // The template convex file: record 3 has four fields.
        let bad = parse_poses(
            "4\n0 0 0 1 1\n0 0 0 3 0\n0.5 0 0 0\n0 3 0 0 0",
            "convex_poses.txt",
        );
        let msg = bad.unwrap_err().to_string();
        assert_eq!(
            msg,
            "convex_poses.txt: record 3 (line 4): expected 5 fields `start_x start_y goal_x goal_y should_exist`, found 4"
        );
        assert!(
            parse_poses("2\n0 0 0 1 1\n", "f")
                .unwrap_err()
                .to_string()
                .contains("record 2")
        );
        assert!(
            parse_poses("1\n0 0 0 1 1\n1 1 1 1 1", "f")
                .unwrap_err()
                .to_string()
                .contains("more records")
        );
        assert!(
            parse_poses("1\n0 0 0 1 2", "f")
                .unwrap_err()
                .to_string()
                .contains("not 0 or 1")
        );
    }

    #[test]
    fn a_huge_record_count_is_an_error_not_an_allocation() {
        // Seen while writing the fuzz targets: `with_capacity(count)` aborted on
        // capacity overflow (or asked for exabytes) before the records were read.
        let e = parse_poses("18446744073709551615\n0 0 0 1 1\n", "huge.txt")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("huge.txt: record 2 (line 2): missing"), "{e}");
    }

    #[test]
    fn judge_counts_an_obstacle_at_exactly_the_radius() {
        let g = geometry(9, 9, 0.05, (0.0, 0.0));
        let mut grid = OccupancyGrid::new(g);
        grid.cells.fill(-10);
        grid.set(Cell::new(6, 4), 5);
        // Two cells (0.1 m) away: unsafe.
        assert!(!pose_is_safe(&grid, g.center_of(Cell::new(4, 4))));
        // (dx, dy) = (2, 1) is 0.1118 m: outside the radius, safe.
        assert!(pose_is_safe(&grid, g.center_of(Cell::new(4, 3))));
        assert!(pose_is_safe(&grid, g.center_of(Cell::new(3, 4))));
        // Unknown cells do not make a pose unsafe; cells off the grid count as free.
        grid.set(Cell::new(6, 4), 0);
        assert!(pose_is_safe(&grid, g.center_of(Cell::new(0, 0))));
    }

    #[test]
    fn run_map_judges_found_and_not_found() {
        // A free 40x20 room with an occupied border.
        let grid = grid_from_rows(&room_rows(40, 20, |_, _| '.'), (-1.0, -0.5));
        let pairs = [
            PosePair {
                start: (-0.7, 0.0),
                goal: (0.7, 0.1),
                should_exist: true,
            },
            PosePair {
                start: (-0.7, 0.0),
                goal: (0.93, 0.0),
                should_exist: false,
            }, // too close
            PosePair {
                start: (-5.0, 0.0),
                goal: (0.0, 0.0),
                should_exist: false,
            }, // off the grid
            PosePair {
                start: (-0.7, 0.0),
                goal: (0.0, 0.0),
                should_exist: false,
            }, // wrongly expected
        ];
        let opts = SuiteOptions {
            repeats: 2,
            ..SuiteOptions::default()
        };
        let r = run_map("test_room", &grid, &pairs, &opts);
        let verdicts: Vec<(bool, bool, bool)> = r
            .pairs
            .iter()
            .map(|p| (p.found, p.valid, p.correct))
            .collect();
        assert_eq!(
            verdicts,
            vec![
                (true, true, true),
                (false, false, true),
                (false, false, true),
                (true, true, false)
            ]
        );
        assert_eq!(r.pairs[1].no_path, Some(NoPathReason::GoalBlocked));
        assert_eq!(r.pairs[2].no_path, Some(NoPathReason::StartOffGrid));
        assert!(!r.passed());
        assert_eq!((r.times_us(true).len(), r.times_us(false).len()), (4, 4));
        let text = SuiteReport { maps: vec![r] }.to_string();
        assert!(
            text.contains("Correctly found path between start and goal: (-0.7,0,0) -> (0.7,0.1,0)")
        );
        assert!(text.contains(
            "Incorrectly found valid path between start and goal: (-0.7,0,0) -> (0,0,0)"
        ));
        assert!(
            text.contains("FAILED! test_room") && text.contains("INCOMPLETE: Passed 0 of 1 tests.")
        );
    }
}

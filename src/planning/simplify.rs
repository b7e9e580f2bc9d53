//! Path simplification (`Plan` stage): A*'s cell-by-cell path cut down to the few
//! waypoints a controller needs, without leaving the cells the robot may occupy.
//!
//! Greedy line of sight, the "string pulling" post-pass of Botea, Müller & Schaeffer,
//! "Near Optimal Hierarchical Path-Finding" (2004, section 4): from the current waypoint's
//! path cell `a`, the next waypoint is a later path cell `j` such that every cell of
//! Bresenham's line from `a` to `j` ([`walk_line`]) clears the robot radius
//! ([`ObstacleDistanceGrid::is_traversable`]). `j` is found by galloping (`a + 1, a + 2,
//! a + 4, ...` while clear) then bisecting between the last clear and first blocked
//! candidate, so a path of `n` cells costs `O(n log n)` cell checks rather than the
//! `O(n^2)` of trying every `j`; the `j` found is clear and `j + 1` is not (or is past the
//! goal). The next cell is always clear (both cells are on the path), so it ends. The
//! first waypoint is the start and the last the goal, exactly as given to the planner.

use super::astar::Path;
use super::obstacle_distance::ObstacleDistanceGrid;
use crate::mapping::Cell;
use crate::mapping::bresenham::walk_line;

/// True when every cell of the line from `a` to `b` clears `radius_m`.
fn line_is_clear(grid: &ObstacleDistanceGrid, radius_m: f64, a: Cell, b: Cell) -> bool {
    walk_line(a, b, |c| grid.is_traversable(c, radius_m))
}

/// True when every cell on the lines between consecutive world points of `points`
/// clears `robot_radius_m` (a planned path the map has not closed since).
pub fn path_is_clear(
    grid: &ObstacleDistanceGrid,
    robot_radius_m: f64,
    points: &[(f64, f64)],
) -> bool {
    let g = grid.geometry();
    points.windows(2).all(|w| {
        line_is_clear(
            grid,
            robot_radius_m,
            g.cell_of(w[0].0, w[0].1),
            g.cell_of(w[1].0, w[1].1),
        )
    })
}

/// The waypoints of `path` after greedy line-of-sight simplification: the start, the
/// centres of the cells where the path must turn, and the goal. Every cell on the line
/// between consecutive waypoints' cells clears `robot_radius_m`.
pub fn simplify(grid: &ObstacleDistanceGrid, robot_radius_m: f64, path: &Path) -> Vec<(f64, f64)> {
    let cells = &path.cells;
    let (Some(&start), Some(&goal)) = (path.waypoints.first(), path.waypoints.last()) else {
        return Vec::new();
    };
    let mut out = vec![start];
    let last = cells.len().saturating_sub(1);
    let mut anchor = 0;
    while anchor < last {
        let clear = |j: usize| line_is_clear(grid, robot_radius_m, cells[anchor], cells[j]);
        // Gallop: `ok` is clear, `bad` (if not past the goal) is not.
        let (mut ok, mut step) = (anchor + 1, 1);
        let mut bad = last + 1;
        while ok < last {
            let next = (ok + step).min(last);
            if !clear(next) {
                bad = next;
                break;
            }
            ok = next;
            step *= 2;
        }
        // Bisect down to adjacent `ok` and `bad`.
        while bad - ok > 1 && ok < last {
            let mid = ok + (bad - ok) / 2;
            if clear(mid) {
                ok = mid;
            } else {
                bad = mid;
            }
        }
        if ok < last {
            out.push(grid.geometry().center_of(cells[ok]));
        }
        anchor = ok;
    }
    out.push(goal);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{grid_from_rows, room_rows};
    use crate::planning::astar::{AstarConfig, plan};

    const R: f64 = 0.05;

    fn world<S: AsRef<str>>(rows: &[S]) -> ObstacleDistanceGrid {
        ObstacleDistanceGrid::new(&grid_from_rows(rows, (0.0, 0.0)))
    }

    fn simplified(grid: &ObstacleDistanceGrid, a: Cell, b: Cell) -> (Path, Vec<(f64, f64)>) {
        let cfg = AstarConfig {
            robot_radius_m: R,
            wall_cost: None,
        };
        let (s, t) = (grid.geometry().center_of(a), grid.geometry().center_of(b));
        let path = plan(grid, s, t, &cfg).unwrap();
        let w = simplify(grid, R, &path);
        (path, w)
    }

    /// Every cell on every segment clears the radius.
    fn assert_segments_safe(grid: &ObstacleDistanceGrid, waypoints: &[(f64, f64)]) {
        let g = grid.geometry();
        for pair in waypoints.windows(2) {
            let (a, b) = (
                g.cell_of(pair[0].0, pair[0].1),
                g.cell_of(pair[1].0, pair[1].1),
            );
            walk_line(a, b, |c| {
                assert!(grid.is_traversable(c, R), "{c:?} on {a:?} -> {b:?}");
                true
            });
        }
    }

    #[test]
    fn open_room_is_one_segment() {
        let grid = world(&room_rows(30, 12, |_, _| '.'));
        let (path, w) = simplified(&grid, Cell::new(2, 2), Cell::new(26, 7));
        assert_eq!(w, vec![path.waypoints[0], *path.waypoints.last().unwrap()]);
        assert_segments_safe(&grid, &w);
    }

    #[test]
    fn l_corridor_turns_once() {
        #[rustfmt::skip]
        let rows = [
            "##########",
            "#.....####",
            "#.....####",
            "#.....####",
            "#.....####",
            "#.....####",
            "#.........",
            "#.........",
            "#.........",
            "#.........",
            "#.........",
            "##########",
        ];
        let grid = world(&rows);
        let (path, w) = simplified(&grid, Cell::new(3, 9), Cell::new(8, 3));
        assert!(path.cells.len() > 3);
        assert_eq!(w.len(), 3, "{w:?}");
        assert_eq!(w[0], grid.geometry().center_of(Cell::new(3, 9)));
        assert_eq!(w[2], grid.geometry().center_of(Cell::new(8, 3)));
        assert_segments_safe(&grid, &w);
    }

    #[test]
    fn around_a_pillar_every_segment_is_safe() {
        let mut rows = vec!["#".repeat(24)];
        for y in 0..16 {
            let pillar = (5..11).contains(&y);
            rows.push(format!(
                "#{}{}{}#",
                ".".repeat(9),
                if pillar { "####" } else { "...." },
                ".".repeat(9)
            ));
        }
        rows.push("#".repeat(24));
        let grid = world(&rows);
        let (path, w) = simplified(&grid, Cell::new(3, 8), Cell::new(20, 9));
        assert!(w.len() >= 3 && w.len() < path.cells.len(), "{w:?}");
        assert_segments_safe(&grid, &w);
        // Waypoints between the ends are cells of the path.
        let g = grid.geometry();
        assert!(
            w[1..w.len() - 1]
                .iter()
                .all(|p| path.cells.contains(&g.cell_of(p.0, p.1)))
        );
    }
}

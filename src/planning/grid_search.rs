//! The A* search core (`Plan` stage): shortest 8-connected paths over a
//! [`PassabilityGrid`], no corner cutting, exact when there are no entry costs.
//!
//! Hart, Nilsson & Raphael, "A Formal Basis for the Heuristic Determination of Minimum
//! Cost Paths" (1968): expand cells in order of `f = g + h`, `g` the cost so far and `h`
//! the octile distance to the goal, `h = D * min(|dx|, |dy|) + S * (max - min)`, which is
//! consistent (each move lowers it by exactly `S`, `D` or `D - S`, never more than the
//! move's cost), so the first time a cell leaves the open list its `g` is optimal. A
//! diagonal move needs both orthogonal neighbours passable. Among equal `f` the cell with
//! the smaller `h` (larger `g`) goes first, then the lower index: on open maps with many
//! equal-length paths this follows one of them instead of widening over all (with f32
//! costs the near-ties defeat the tie-break and the course's maps expand ~35x more cells).
//!
//! Costs are u64 fixed point, `S = 2^32`, `D = round(sqrt2 S)`, so ties are exact, and
//! the rounding cannot let a longer path win: two paths differing by `m` straight and `n`
//! diagonal steps differ in true length by `|m + n sqrt2| = |m^2 - 2n^2| / |m - n sqrt2|
//! >= 1 / (2 sqrt2 |n| + 1)` unless `m = n = 0` (`m^2 - 2n^2` is a non-zero integer),
//! while the fixed-point error is at most `|n| / 2` units of `1/S`: the order is exact while
//! `S > |n| (sqrt2 |n| + 1/2)`, i.e. up to ~55,000 diagonal steps of difference. The
//! reported length is counted exactly, `#straight + #diagonal * sqrt2`, from the path.
//!
//! Buffers are flat arrays indexed by cell with generation counters, so nothing is cleared
//! or allocated per query or per expansion; the open list is a binary heap with lazy
//! deletion. Start and goal in different components (see `passability.rs`) give
//! [`NoPathReason::Unreachable`] before any search.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::passability::{DIAGONAL, PassabilityGrid, STRAIGHT};
use crate::mapping::Cell;

/// Why there is no path.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum NoPathReason {
    /// The start is off the grid.
    #[error("the start is off the grid")]
    StartOffGrid,
    /// The goal is off the grid.
    #[error("the goal is off the grid")]
    GoalOffGrid,
    /// The start cell is an obstacle or within the robot radius of one.
    #[error("the start is in or too close to an obstacle")]
    StartBlocked,
    /// The goal cell is an obstacle or within the robot radius of one.
    #[error("the goal is in or too close to an obstacle")]
    GoalBlocked,
    /// Start and goal are passable but not connected.
    #[error("the goal cannot be reached from the start")]
    Unreachable,
}

/// The error of a failed plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("no path: {reason}")]
pub struct NoPath {
    /// Why.
    pub reason: NoPathReason,
}

impl From<NoPathReason> for NoPath {
    fn from(reason: NoPathReason) -> Self {
        Self { reason }
    }
}

/// A path as cells, from the search core.
#[derive(Clone, Debug, PartialEq)]
pub struct CellPath {
    /// The cells from start to goal, both included.
    pub cells: Vec<Cell>,
    /// Number of straight moves.
    pub straight_steps: usize,
    /// Number of diagonal moves.
    pub diagonal_steps: usize,
    /// Cells taken off the open list.
    pub expanded: usize,
}

impl CellPath {
    /// Length in cells, exactly `straight + diagonal * sqrt2`.
    pub fn length_cells(&self) -> f64 {
        self.straight_steps as f64 + self.diagonal_steps as f64 * std::f64::consts::SQRT_2
    }
}

/// An open-list entry; the heap's greatest is the lowest `f`, then lowest `h`, then index.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Open {
    f: u64,
    h: u64,
    index: u32,
}

impl Ord for Open {
    fn cmp(&self, o: &Self) -> Ordering {
        (o.f, o.h, o.index).cmp(&(self.f, self.h, self.index))
    }
}

impl PartialOrd for Open {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// The eight moves as (dx, dy); the first four are straight.
const MOVES: [(i64, i64); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];

/// Reusable search buffers: flat per-cell arrays, valid where a cell's stamp is the
/// current `generation`. They grow to the largest grid searched and are never cleared.
/// Cells are indexed by `u32`, so grids may have up to 2^32 cells.
#[derive(Debug, Default)]
pub struct GridSearch {
    g: Vec<u64>,
    parent: Vec<u32>,
    /// `generation` when `g` and `parent` of the cell are from the current query.
    seen: Vec<u32>,
    /// `generation` when the cell has been expanded in the current query.
    closed: Vec<u32>,
    generation: u32,
    heap: BinaryHeap<Open>,
}

impl GridSearch {
    /// Empty buffers (they grow on first use).
    pub fn new() -> Self {
        Self::default()
    }

    /// A shortest path between two cells of `space`.
    ///
    /// # Errors
    /// [`NoPath`] when an end is off the grid or impassable, or they are not connected.
    pub fn search(
        &mut self,
        space: &PassabilityGrid,
        start: Cell,
        goal: Cell,
    ) -> Result<CellPath, NoPath> {
        let s = space
            .index_of(start.x.into(), start.y.into())
            .ok_or(NoPathReason::StartOffGrid)?;
        let t = space
            .index_of(goal.x.into(), goal.y.into())
            .ok_or(NoPathReason::GoalOffGrid)?;
        if !space.is_passable(s) {
            return Err(NoPathReason::StartBlocked.into());
        }
        if !space.is_passable(t) {
            return Err(NoPathReason::GoalBlocked.into());
        }
        if space.component(s) != space.component(t) {
            return Err(NoPathReason::Unreachable.into());
        }
        self.begin(space.width() * space.height());
        // Same component, so the search reaches the goal.
        let expanded = self.run(space, s, Some(t));
        let w = space.width();
        let mut cells = vec![goal];
        let (mut straight_steps, mut diagonal_steps) = (0, 0);
        let mut i = t;
        while i != s {
            let p = self.parent[i] as usize;
            if i % w != p % w && i / w != p / w {
                diagonal_steps += 1;
            } else {
                straight_steps += 1;
            }
            cells.push(Cell::new((p % w) as i32, (p / w) as i32));
            i = p;
        }
        cells.reverse();
        Ok(CellPath {
            cells,
            straight_steps,
            diagonal_steps,
            expanded,
        })
    }

    /// Dijkstra from `start` over its whole component: afterwards [`Self::reached_cost`]
    /// gives every reached cell's path cost. Returns false (and reaches nothing) when
    /// `start` is off the grid or impassable.
    pub fn explore_from(&mut self, space: &PassabilityGrid, start: Cell) -> bool {
        let s = space
            .index_of(start.x.into(), start.y.into())
            .filter(|&i| space.is_passable(i));
        self.begin(space.width() * space.height());
        if let Some(s) = s {
            self.run(space, s, None);
        }
        s.is_some()
    }

    /// The fixed-point path cost ([`STRAIGHT`] per straight step) of a cell reached by the
    /// last query, `None` when it was not reached.
    pub fn reached_cost(&self, index: usize) -> Option<u64> {
        (self.generation != 0 && self.seen.get(index) == Some(&self.generation))
            .then(|| self.g[index])
    }

    /// Grows the buffers to `n` cells now, so that queries on grids up to that size
    /// allocate nothing but their result.
    pub fn reserve(&mut self, n: usize) {
        if self.g.len() < n {
            self.g.resize(n, 0);
            self.parent.resize(n, 0);
            self.seen.resize(n, 0);
            self.closed.resize(n, 0);
            self.heap.reserve(n / 8);
        }
    }

    /// Starts a query: grows the buffers and moves to a fresh generation.
    fn begin(&mut self, n: usize) {
        self.reserve(n);
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.seen.fill(0);
            self.closed.fill(0);
            self.generation = 1;
        }
        self.heap.clear();
    }

    /// Best-first search from `s` after [`Self::begin`]; stops when `t` is expanded (never
    /// with `t = None`, which with `h = 0` is Dijkstra). Returns the number expanded.
    fn run(&mut self, space: &PassabilityGrid, s: usize, t: Option<usize>) -> usize {
        let w = space.width();
        let stamp = self.generation;
        let h = |i: usize| match t {
            Some(t) => {
                let dx = (i % w).abs_diff(t % w) as u64;
                let dy = (i / w).abs_diff(t / w) as u64;
                DIAGONAL * dx.min(dy) + STRAIGHT * dx.abs_diff(dy)
            }
            None => 0,
        };
        self.g[s] = 0;
        self.seen[s] = stamp;
        self.heap.push(Open {
            f: h(s),
            h: h(s),
            index: s as u32,
        });
        let mut expanded = 0;
        while let Some(Open { index, .. }) = self.heap.pop() {
            let i = index as usize;
            if self.closed[i] == stamp {
                continue; // a stale entry (lazy deletion)
            }
            self.closed[i] = stamp;
            expanded += 1;
            if Some(i) == t {
                break;
            }
            let (x, y) = ((i % w) as i64, (i / w) as i64);
            for (k, &(dx, dy)) in MOVES.iter().enumerate() {
                let (nx, ny) = (x + dx, y + dy);
                let diagonal = k >= 4;
                if !space.is_passable_xy(nx, ny)
                    || (diagonal && !(space.is_passable_xy(nx, y) && space.is_passable_xy(x, ny)))
                {
                    continue;
                }
                let n = ny as usize * w + nx as usize;
                if self.closed[n] == stamp {
                    continue;
                }
                let step = if diagonal { DIAGONAL } else { STRAIGHT };
                let g = self.g[i] + step + space.entry_cost(n);
                if self.seen[n] != stamp || g < self.g[n] {
                    self.g[n] = g;
                    self.parent[n] = index;
                    self.seen[n] = stamp;
                    let hn = h(n);
                    self.heap.push(Open {
                        f: g + hn,
                        h: hn,
                        index: n as u32,
                    });
                }
            }
        }
        expanded
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A mask from rows written top (highest y) first: `#` blocked, anything else open.
    fn mask(rows: &[&str]) -> PassabilityGrid {
        let (w, h) = (rows[0].len(), rows.len());
        let mut m = vec![false; w * h];
        for (r, row) in rows.iter().enumerate() {
            for (x, ch) in row.chars().enumerate() {
                m[(h - 1 - r) * w + x] = ch != '#';
            }
        }
        PassabilityGrid::from_mask(w, h, m)
    }

    fn c(x: i32, y: i32) -> Cell {
        Cell::new(x, y)
    }

    #[test]
    fn straight_line_expands_only_the_line() {
        let space = PassabilityGrid::from_mask(50, 50, vec![true; 2500]);
        let p = GridSearch::new()
            .search(&space, c(0, 25), c(49, 25))
            .unwrap();
        assert_eq!((p.straight_steps, p.diagonal_steps), (49, 0));
        assert_eq!(p.expanded, 50);
        assert!(p.cells.iter().all(|q| q.y == 25));
    }

    #[test]
    fn ties_follow_one_path() {
        // 5 diagonal and 5 straight moves in any order are all optimal; the h tie-break
        // expands only the cells of one of them.
        let space = PassabilityGrid::from_mask(30, 30, vec![true; 900]);
        let p = GridSearch::new().search(&space, c(3, 4), c(13, 9)).unwrap();
        assert_eq!((p.straight_steps, p.diagonal_steps), (5, 5));
        assert_eq!(p.length_cells(), 5.0 + 5.0 * std::f64::consts::SQRT_2);
        assert_eq!(p.expanded, 11);
    }

    #[test]
    fn no_corner_cutting() {
        let space = mask(&["...", "...", ".#."]);
        let p = GridSearch::new().search(&space, c(0, 0), c(2, 0)).unwrap();
        // Cutting past the block would be 2 diagonals; without it, up, over and down.
        assert_eq!(p.cells, vec![c(0, 0), c(0, 1), c(1, 1), c(2, 1), c(2, 0)]);
        assert_eq!(p.length_cells(), 4.0);
    }

    #[test]
    fn reasons() {
        let space = mask(&["..#..", "..#..", "....#", "..##."]);
        let mut s = GridSearch::new();
        let err = |r: Result<CellPath, NoPath>| r.unwrap_err().reason;
        assert_eq!(
            err(s.search(&space, c(-1, 0), c(0, 0))),
            NoPathReason::StartOffGrid
        );
        assert_eq!(
            err(s.search(&space, c(0, 0), c(5, 0))),
            NoPathReason::GoalOffGrid
        );
        assert_eq!(
            err(s.search(&space, c(2, 0), c(0, 0))),
            NoPathReason::StartBlocked
        );
        assert_eq!(
            err(s.search(&space, c(0, 0), c(4, 1))),
            NoPathReason::GoalBlocked
        );
        // (4, 0) only touches (3, 1) at a corner: unreachable, and nothing is searched.
        assert_eq!(
            err(s.search(&space, c(0, 0), c(4, 0))),
            NoPathReason::Unreachable
        );
        let p = s.search(&space, c(0, 0), c(4, 3)).unwrap();
        // Through the only gap, (2, 1); the corners at (4, 1) and (2, 2) cost a straight step each.
        assert_eq!((p.straight_steps, p.diagonal_steps), (3, 2));
        let same = s.search(&space, c(1, 1), c(1, 1)).unwrap();
        assert_eq!((same.length_cells(), same.cells), (0.0, vec![c(1, 1)]));
    }

    #[test]
    fn explore_from_gives_costs() {
        let space = mask(&["...", ".#."]);
        let mut s = GridSearch::new();
        assert!(s.explore_from(&space, c(0, 0)));
        let cost = |i| s.reached_cost(i);
        assert_eq!(cost(0), Some(0));
        assert_eq!(cost(1), None); // blocked
        assert_eq!(cost(3), Some(STRAIGHT));
        // (1, 1) and (2, 0) lie past corners of the block: straight steps only.
        assert_eq!(cost(4), Some(2 * STRAIGHT));
        assert_eq!(cost(5), Some(3 * STRAIGHT));
        assert_eq!(cost(2), Some(4 * STRAIGHT));
        assert!(!s.explore_from(&space, c(1, 0)));
        assert_eq!(s.reached_cost(0), None);
    }
}

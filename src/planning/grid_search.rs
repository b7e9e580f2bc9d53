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
//! Buffers are flat: one 16-byte record per cell (`g`, parent, stamp) whose stamp tells
//! whether it belongs to the current query (seen) or was also expanded (closed), so
//! nothing is cleared or allocated per query or per expansion. The open list is a radix
//! heap with lazy deletion (`open_list.rs`); the moves allowed from each cell are a
//! precomputed bit mask (`passability.rs`), so the inner loop has no bounds or corner
//! checks, and `h` comes from coordinates (one division per expansion, none per move).
//! Start and goal in different components (see `passability.rs`) give
//! [`NoPathReason::Unreachable`] before any search.

use super::open_list::{Open, OpenList};
use super::passability::{DIAGONAL, DIAGONAL_MOVES, MOVES, PassabilityGrid, STRAIGHT};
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

/// One cell's search state; valid for the current query when `stamp >> 1` is its
/// generation, the low bit telling whether the cell has been expanded.
#[derive(Clone, Copy, Debug, Default)]
struct Node {
    g: u64,
    parent: u32,
    stamp: u32,
}

/// Reusable search buffers: one [`Node`] per cell, valid where its stamp is of the
/// current `generation`. They grow to the largest grid searched and are never cleared
/// (but once every 2^31 queries). Cells are indexed by `u32`, so grids may have up to
/// 2^32 cells.
#[derive(Debug, Default)]
pub struct GridSearch {
    nodes: Vec<Node>,
    generation: u32,
    open: OpenList,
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
        let expanded = self.run::<true>(space, s, t);
        let w = space.width();
        let mut cells = vec![goal];
        let (mut straight_steps, mut diagonal_steps) = (0, 0);
        let mut i = t;
        while i != s {
            let p = self.nodes[i].parent as usize;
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
            self.run::<false>(space, s, 0);
        }
        s.is_some()
    }

    /// The fixed-point path cost ([`STRAIGHT`] per straight step) of a cell reached by the
    /// last query, `None` when it was not reached.
    pub fn reached_cost(&self, index: usize) -> Option<u64> {
        let n = self.nodes.get(index)?;
        (self.generation != 0 && n.stamp >> 1 == self.generation).then_some(n.g)
    }

    /// Grows the buffers to `n` cells now, so that queries on grids up to that size
    /// allocate nothing but their result.
    pub fn reserve(&mut self, n: usize) {
        if self.nodes.len() < n {
            self.nodes.resize(n, Node::default());
            self.open.reserve(n / 8);
        }
    }

    /// Starts a query: grows the buffers and moves to a fresh generation.
    fn begin(&mut self, n: usize) {
        self.reserve(n);
        self.generation += 1;
        if self.generation >= 1 << 31 {
            self.nodes.fill(Node::default());
            self.generation = 1;
        }
        self.open.clear();
    }

    /// Best-first search from `s` after [`Self::begin`]: A* that stops when `t` is
    /// expanded, or with `ASTAR = false` Dijkstra (`h = 0`) over the whole component.
    /// Returns the number expanded.
    fn run<const ASTAR: bool>(&mut self, space: &PassabilityGrid, s: usize, t: usize) -> usize {
        let w = space.width();
        let (seen, closed) = (self.generation << 1, (self.generation << 1) | 1);
        let (tx, ty) = ((t % w) as i64, (t / w) as i64);
        let h = |x: i64, y: i64| {
            if ASTAR {
                let (dx, dy) = (x.abs_diff(tx), y.abs_diff(ty));
                DIAGONAL * dx.min(dy) + STRAIGHT * dx.abs_diff(dy)
            } else {
                0
            }
        };
        let offsets = space.move_offsets();
        let entry = space.entry_costs();
        let nodes = &mut self.nodes;
        nodes[s] = Node {
            g: 0,
            parent: s as u32,
            stamp: seen,
        };
        let hs = h((s % w) as i64, (s / w) as i64);
        self.open.push(Open {
            f: hs,
            h: hs,
            index: s as u32,
        });
        let mut expanded = 0;
        while let Some(Open { index, .. }) = self.open.pop() {
            let i = index as usize;
            if nodes[i].stamp == closed {
                continue; // a stale entry (lazy deletion)
            }
            nodes[i].stamp = closed;
            expanded += 1;
            if ASTAR && i == t {
                break;
            }
            let gi = nodes[i].g;
            let (x, y) = ((i % w) as i64, (i / w) as i64);
            let moves = space.moves(i);
            // Straight moves (bits 0-3), then diagonal ones (bits 4-7), in MOVES order.
            for (mut bits, step) in [
                (moves & !DIAGONAL_MOVES, STRAIGHT),
                (moves & DIAGONAL_MOVES, DIAGONAL),
            ] {
                while bits != 0 {
                    let k = bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    let n = i.wrapping_add_signed(offsets[k]);
                    let node = &mut nodes[n];
                    if node.stamp == closed {
                        continue;
                    }
                    let g = gi + step + if entry.is_empty() { 0 } else { entry[n] };
                    if node.stamp != seen || g < node.g {
                        *node = Node {
                            g,
                            parent: index,
                            stamp: seen,
                        };
                        let (dx, dy) = MOVES[k];
                        let hn = h(x + dx, y + dy);
                        self.open.push(Open {
                            f: g + hn,
                            h: hn,
                            index: n as u32,
                        });
                    }
                }
            }
        }
        expanded
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::mask_from_rows as mask;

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

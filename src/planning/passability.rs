//! What the A* search core sees (`Plan` stage): which cells may be entered, the extra
//! cost of entering each, and the connected components of the passable cells.
//!
//! Built either from the [`ObstacleDistanceGrid`] (passable = clears the robot radius,
//! [`clears`]) or from a plain boolean mask (Moving AI benchmark maps), so one search serves
//! both. Costs are u64 fixed point, one straight step = [`STRAIGHT`]; see
//! `grid_search.rs` for why. The optional wall cost adds, on entering a cell at obstacle distance `d`,
//! `weight * STRAIGHT * ((m - d) / (m - r))^2` for `r < d < m` (`r` robot radius, `m`
//! `max_distance_m`), so paths keep to the middle of corridors narrower than `2m`.
//!
//! Components: with no corner cutting a diagonal move needs both orthogonal neighbours
//! passable, so two cells are connected by A*'s moves exactly when they are 4-connected;
//! a row-major flood fill labels them, and start and goal in different components means
//! no path without searching (the course's impassable `narrow` pair would otherwise
//! expand ~44,000 cells).
//!
//! Moves: for each cell, one bit per move of [`MOVES`] that A* may take from it (the
//! target on the grid and passable, and for a diagonal both orthogonal neighbours too),
//! computed once here so the search's inner loop has no bounds or corner checks.

use serde::{Deserialize, Serialize};

use super::obstacle_distance::{ObstacleDistanceGrid, clears};

/// Fixed-point cost of a straight step (2^32).
pub const STRAIGHT: u64 = 1 << 32;
/// Fixed-point cost of a diagonal step: `round(sqrt(2) * 2^32)`.
pub const DIAGONAL: u64 = 6_074_001_000;

/// Label of impassable cells in [`PassabilityGrid::component`].
pub const NO_COMPONENT: u32 = u32::MAX;

/// The eight moves as (dx, dy); the first four are straight, the last four diagonal.
/// Bit `k` of [`PassabilityGrid::moves`] is move `k`.
pub const MOVES: [(i64, i64); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];

/// The bits of the diagonal moves in a [`PassabilityGrid::moves`] mask.
pub const DIAGONAL_MOVES: u8 = 0b1111_0000;

/// Passable cells, entry costs and components of a `width` x `height` row-major grid.
#[derive(Clone, Debug, PartialEq)]
pub struct PassabilityGrid {
    width: usize,
    height: usize,
    passable: Vec<bool>,
    /// Extra fixed-point cost of entering each cell; empty when there is none.
    entry_cost: Vec<u64>,
    component: Vec<u32>,
    /// Per cell, bit `k` set when move `k` of [`MOVES`] may be taken from it.
    moves: Vec<u8>,
}

/// The wall cost: an extra cost for entering cells near obstacles (see the file header).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WallCostConfig {
    /// Obstacle distance at which the wall cost falls to zero. Default 0.5 m: corridors
    /// up to 1 m wide are driven down the middle.
    pub max_distance_m: f64,
    /// Extra cost of entering a cell right at the robot radius, in straight steps; it
    /// falls off quadratically to 0 at `max_distance_m`. Default 1.0; 0 disables it.
    pub weight: f64,
}

impl Default for WallCostConfig {
    fn default() -> Self {
        Self {
            max_distance_m: 0.5,
            weight: 1.0,
        }
    }
}

impl PassabilityGrid {
    /// A grid from a row-major mask (`passable.len()` must be `width * height`, otherwise
    /// the mask is cut or padded with impassable cells) with no entry costs.
    pub fn from_mask(width: usize, height: usize, mut passable: Vec<bool>) -> Self {
        passable.resize(width * height, false);
        let component = label_components(width, height, &passable);
        let mut out = Self {
            width,
            height,
            passable,
            entry_cost: Vec::new(),
            component,
            moves: Vec::new(),
        };
        out.moves = (0..width * height)
            .map(|i| {
                let (x, y) = ((i % width) as i64, (i / width) as i64);
                let mut mask = 0u8;
                for (k, &(dx, dy)) in MOVES.iter().enumerate() {
                    let (nx, ny) = (x + dx, y + dy);
                    let open = out.is_passable_xy(nx, ny)
                        && (k < 4 || (out.is_passable_xy(nx, y) && out.is_passable_xy(x, ny)));
                    mask |= u8::from(open) << k;
                }
                mask
            })
            .collect();
        out
    }

    /// The cells of `grid` that clear `radius_m`, with the wall cost when given.
    pub fn from_distances(
        grid: &ObstacleDistanceGrid,
        radius_m: f64,
        wall: Option<WallCostConfig>,
    ) -> Self {
        let g = grid.geometry();
        let d = grid.distances_m();
        let mut out = Self::from_mask(
            g.width,
            g.height,
            d.iter().map(|&d| clears(d, radius_m)).collect(),
        );
        if let Some(w) = wall.filter(|w| w.weight > 0.0 && w.max_distance_m > radius_m) {
            let span = w.max_distance_m - radius_m;
            out.entry_cost = d
                .iter()
                .map(|&d| {
                    let t = ((w.max_distance_m - f64::from(d)) / span).clamp(0.0, 1.0);
                    (w.weight * t * t * STRAIGHT as f64).round() as u64
                })
                .collect();
        }
        out
    }

    /// Number of columns.
    #[inline]
    pub fn width(&self) -> usize {
        self.width
    }

    /// Number of rows.
    #[inline]
    pub fn height(&self) -> usize {
        self.height
    }

    /// True when the cell at a row-major index may be entered (false off the grid).
    #[inline]
    pub fn is_passable(&self, index: usize) -> bool {
        self.passable.get(index).copied().unwrap_or(false)
    }

    /// Row-major index of cell (x, y); `None` off the grid.
    #[inline]
    pub fn index_of(&self, x: i64, y: i64) -> Option<usize> {
        (x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height)
            .then(|| y as usize * self.width + x as usize)
    }

    /// True when cell (x, y) is on the grid and passable.
    #[inline]
    pub fn is_passable_xy(&self, x: i64, y: i64) -> bool {
        self.index_of(x, y).is_some_and(|i| self.passable[i])
    }

    /// Extra fixed-point cost of entering the cell at `index` (0 without a wall cost).
    #[inline]
    pub fn entry_cost(&self, index: usize) -> u64 {
        self.entry_cost.get(index).copied().unwrap_or(0)
    }

    /// True when some cell has a non-zero entry cost.
    #[inline]
    pub fn has_entry_costs(&self) -> bool {
        !self.entry_cost.is_empty()
    }

    /// The moves A* may take from the cell at `index`: bit `k` for move `k` of [`MOVES`]
    /// (0 off the grid). Impassable cells may have moves out; the search never stands on
    /// one.
    #[inline]
    pub fn moves(&self, index: usize) -> u8 {
        self.moves.get(index).copied().unwrap_or(0)
    }

    /// The row-major index offset of each move of [`MOVES`] (`dy * width + dx`).
    pub fn move_offsets(&self) -> [isize; 8] {
        MOVES.map(|(dx, dy)| dy as isize * self.width as isize + dx as isize)
    }

    /// The extra entry costs per cell (empty when there are none).
    #[inline]
    pub fn entry_costs(&self) -> &[u64] {
        &self.entry_cost
    }

    /// Component label of the cell at `index`: equal labels are mutually reachable;
    /// [`NO_COMPONENT`] for impassable cells.
    #[inline]
    pub fn component(&self, index: usize) -> u32 {
        self.component.get(index).copied().unwrap_or(NO_COMPONENT)
    }
}

/// 4-connected component labels, numbered in row-major order of each component's first
/// cell (deterministic); impassable cells get [`NO_COMPONENT`].
fn label_components(width: usize, height: usize, passable: &[bool]) -> Vec<u32> {
    let mut label = vec![NO_COMPONENT; passable.len()];
    let mut stack = Vec::new();
    let mut next = 0u32;
    for seed in 0..passable.len() {
        if !passable[seed] || label[seed] != NO_COMPONENT {
            continue;
        }
        label[seed] = next;
        stack.push(seed);
        while let Some(i) = stack.pop() {
            let (x, y) = (i % width, i / width);
            let neighbours = [
                (x > 0).then(|| i - 1),
                (x + 1 < width).then(|| i + 1),
                (y > 0).then(|| i - width),
                (y + 1 < height).then(|| i + width),
            ];
            for n in neighbours.into_iter().flatten() {
                if passable[n] && label[n] == NO_COMPONENT {
                    label[n] = next;
                    stack.push(n);
                }
            }
        }
        next += 1;
    }
    label
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::geometry;
    use crate::mapping::{Cell, OccupancyGrid};

    #[test]
    fn diagonal_constant_is_rounded_sqrt2() {
        let exact = std::f64::consts::SQRT_2 * STRAIGHT as f64;
        assert!(
            (DIAGONAL as f64 - exact).abs() <= 0.5 + 1e-3,
            "{}",
            DIAGONAL as f64 - exact
        );
    }

    #[test]
    fn components_are_four_connected() {
        // Two cells touching only at a corner are different components (no corner cutting).
        #[rustfmt::skip]
        let mask = [
            true,  false, true,
            false, true,  true,
            true,  false, false,
        ];
        let p = PassabilityGrid::from_mask(3, 3, mask.to_vec());
        let labels: Vec<u32> = (0..9).map(|i| p.component(i)).collect();
        let n = NO_COMPONENT;
        assert_eq!(labels, vec![0, n, 1, n, 1, 1, 2, n, n]);
        assert_eq!(p.component(9), NO_COMPONENT);
        assert!(!p.is_passable_xy(-1, 0) && !p.is_passable_xy(0, 3) && p.is_passable_xy(2, 1));
    }

    #[test]
    fn moves_forbid_corner_cutting_and_leaving_the_grid() {
        // Row y = 0 first: (1, 0) is blocked.
        #[rustfmt::skip]
        let mask = [
            true, false, true,
            true, true,  true,
            true, true,  true,
        ];
        let p = PassabilityGrid::from_mask(3, 3, mask.to_vec());
        let bits = |i| {
            (0..8)
                .filter(|k| p.moves(i) >> k & 1 == 1)
                .map(|k| MOVES[k])
                .collect::<Vec<_>>()
        };
        // (0, 0): right is blocked, and so is the diagonal past it.
        assert_eq!(bits(0), vec![(0, 1)]);
        // (1, 1): all but down, and neither diagonal beside the block.
        assert_eq!(bits(4), vec![(1, 0), (-1, 0), (0, 1), (1, 1), (-1, 1)]);
        // (2, 2), the top right corner: left, down and down-left only.
        assert_eq!(bits(8), vec![(-1, 0), (0, -1), (-1, -1)]);
        assert_eq!(p.moves(9), 0);
        assert_eq!(p.move_offsets(), [1, -1, 3, -3, 4, -2, 2, -4]);
        assert_eq!(p.moves(4) & DIAGONAL_MOVES, 0b0101_0000);
    }

    #[test]
    fn wall_cost_falls_off_to_max_distance() {
        // A 1x7 corridor at 0.1 m: obstacles at both ends, free inside.
        let mut grid = OccupancyGrid::new(geometry(7, 1, 0.1, (0.0, 0.0)));
        for x in 1..6 {
            grid.set(Cell::new(x, 0), -5);
        }
        let d = ObstacleDistanceGrid::new(&grid);
        let wall = WallCostConfig {
            max_distance_m: 0.3,
            weight: 2.0,
        };
        let p = PassabilityGrid::from_distances(&d, 0.05, Some(wall));
        let passable: Vec<bool> = (0..7).map(|i| p.is_passable(i)).collect();
        assert_eq!(passable, vec![false, true, true, true, true, true, false]);
        // d = 0.1: t = (0.3 - 0.1) / 0.25 = 0.8 -> 2 * 0.64 = 1.28 straight steps.
        let want = (1.28 * STRAIGHT as f64).round() as u64;
        assert!(
            p.entry_cost(1).abs_diff(want) < 1 << 8,
            "{}",
            p.entry_cost(1)
        );
        // d = 0.3 (the middle): no cost.
        assert_eq!(p.entry_cost(3), 0);
        assert!(PassabilityGrid::from_distances(&d, 0.05, None).entry_cost(1) == 0);
    }
}

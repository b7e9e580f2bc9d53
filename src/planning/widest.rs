//! The widest way from a start to every cell: for each cell `c`, the largest clearance
//! at which the planner's moves connect it to the start,
//! `w(c) = max over 4-connected paths P from s to c of min over p in P of d(p)`,
//! with `d` the obstacle distance (a bottleneck, or maximin, path). The planner's moves
//! connect exactly the 4-connected cells (`passability`), so a cell is reachable at a
//! radius `r` when `w(c) > r`, as [`clears`](super::obstacle_distance::clears) judges.
//! Computed by a Dijkstra that settles the largest bottleneck first; ties go to the
//! lower index, so the result does not depend on the heap.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::obstacle_distance::ObstacleDistanceGrid;
use crate::mapping::Cell;

/// `w(c)` for every cell of `grid` (row-major, m); 0 for cells no path reaches and for
/// a start off the grid.
pub fn widest_clearance(grid: &ObstacleDistanceGrid, start: Cell) -> Vec<f32> {
    let g = grid.geometry();
    let d = grid.distances_m();
    let mut w = vec![0.0f32; d.len()];
    let Some(s) = g.index(start) else { return w };
    // Non-negative f32 values order as their bits do.
    let mut heap = BinaryHeap::from([(d[s].to_bits(), Reverse(s))]);
    let mut done = vec![false; d.len()];
    w[s] = d[s];
    while let Some((bits, Reverse(i))) = heap.pop() {
        if done[i] {
            continue;
        }
        done[i] = true;
        let here = f32::from_bits(bits);
        let (x, y) = ((i % g.width) as i32, (i / g.width) as i32);
        for (dx, dy) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
            let Some(n) = g.index(Cell::new(x + dx, y + dy)) else {
                continue;
            };
            let through = here.min(d[n]);
            if !done[n] && through > w[n] {
                w[n] = through;
                heap.push((through.to_bits(), Reverse(n)));
            }
        }
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::drawn_grid;

    #[test]
    fn the_widest_way_is_limited_by_its_narrowest_gap() {
        // Two rooms joined by a 1-cell gap in a wall at x = 5 (0.1 m cells).
        let rows = [
            "###########",
            "#....#....#",
            "#....#....#",
            "#.........#",
            "#....#....#",
            "#....#....#",
            "###########",
        ];
        let m = drawn_grid(&rows, 0.1, (0.0, 0.0));
        let d = ObstacleDistanceGrid::new(&m);
        let w = widest_clearance(&d, Cell::new(2, 3));
        let at = |x, y| w[d.geometry().index(Cell::new(x, y)).unwrap()];
        // The gap cell is 0.1 m from the jambs: every cell beyond is reached at 0.1 m.
        assert!((at(5, 3) - 0.1).abs() < 1e-6);
        assert!((at(8, 3) - 0.1).abs() < 1e-6);
        // In the start room no way keeps wider than the start itself (0.2 m from x = 0).
        assert!((at(3, 3) - 0.2).abs() < 1e-6);
        assert!(d.distance(Cell::new(3, 3)).unwrap() > 0.2);
        // Walls are reached by nothing.
        assert_eq!(at(5, 1), 0.0);
        assert_eq!(widest_clearance(&d, Cell::new(-1, 0)), vec![0.0; w.len()]);
    }
}

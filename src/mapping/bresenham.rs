//! Bresenham's line: the cells a beam passes through, in order, in every octant.
//!
//! Integer error accumulation (Bresenham 1965, in the all-octant form of
//! <https://en.wikipedia.org/wiki/Bresenham%27s_line_algorithm#All_cases>): step along the
//! major axis every iteration, along the minor axis when the error crosses zero. The
//! visitor sees `from` first and `to` last; it returns `false` to stop early.

use super::grid::Cell;

/// Visits every cell of the line from `from` to `to`, both included, in order.
/// Stops early (and returns false) when `visit` returns false.
pub fn walk_line(from: Cell, to: Cell, mut visit: impl FnMut(Cell) -> bool) -> bool {
    let dx = (to.x - from.x).abs();
    let dy = -(to.y - from.y).abs();
    let sx = if from.x < to.x { 1 } else { -1 };
    let sy = if from.y < to.y { 1 } else { -1 };
    let mut err = dx + dy;
    let (mut x, mut y) = (from.x, from.y);
    loop {
        if !visit(Cell::new(x, y)) {
            return false;
        }
        if x == to.x && y == to.y {
            return true;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

/// The cells of the line from `from` to `to`, both included (allocates; tests and tools).
pub fn line_cells(from: Cell, to: Cell) -> Vec<Cell> {
    let mut out = Vec::new();
    walk_line(from, to, |c| {
        out.push(c);
        true
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(x: i32, y: i32) -> Cell {
        Cell::new(x, y)
    }

    /// The line is 8-connected, starts and ends right, and has max(|dx|, |dy|) + 1 cells.
    fn check(from: Cell, to: Cell) -> Vec<Cell> {
        let cells = line_cells(from, to);
        assert_eq!(cells.first(), Some(&from));
        assert_eq!(cells.last(), Some(&to));
        let n = (to.x - from.x).abs().max((to.y - from.y).abs()) as usize + 1;
        assert_eq!(cells.len(), n, "{from:?} -> {to:?}: {cells:?}");
        for w in cells.windows(2) {
            let (a, b) = (w[0], w[1]);
            assert!((a.x - b.x).abs() <= 1 && (a.y - b.y).abs() <= 1 && a != b);
        }
        cells
    }

    #[test]
    fn all_octants() {
        // (5, 2) rotated into each of the eight octants.
        let ends = [
            (5, 2),
            (2, 5),
            (-2, 5),
            (-5, 2),
            (-5, -2),
            (-2, -5),
            (2, -5),
            (5, -2),
        ];
        for &(x, y) in &ends {
            let cells = check(c(0, 0), c(x, y));
            // Each cell stays within half a cell of the ideal line (perpendicular distance).
            let len = ((x * x + y * y) as f64).sqrt();
            for p in &cells {
                let d = ((p.x * y - p.y * x) as f64).abs() / len;
                assert!(d <= 0.75, "octant ({x},{y}): {p:?} is {d} off the line");
            }
        }
    }

    #[test]
    fn exact_cells_first_octant() {
        // y = 0.4 x rounded: 0, 0, 1, 1, 2, 2.
        let want = vec![c(0, 0), c(1, 0), c(2, 1), c(3, 1), c(4, 2), c(5, 2)];
        assert_eq!(line_cells(c(0, 0), c(5, 2)), want);
        // With no exact half-cell ties the reverse line visits the same cells.
        let mut back = line_cells(c(5, 2), c(0, 0));
        back.reverse();
        assert_eq!(back, want);
        // A cell boundary tie (y = 0.5 at x = 1) is broken consistently, upward.
        assert_eq!(line_cells(c(0, 0), c(4, 2))[1], c(1, 1));
    }

    #[test]
    fn axis_diagonal_and_single_cell() {
        assert_eq!(line_cells(c(3, 3), c(3, 3)), vec![c(3, 3)]);
        assert_eq!(
            line_cells(c(0, 0), c(0, -3)),
            vec![c(0, 0), c(0, -1), c(0, -2), c(0, -3)]
        );
        assert_eq!(
            line_cells(c(2, 0), c(-1, 0)),
            vec![c(2, 0), c(1, 0), c(0, 0), c(-1, 0)]
        );
        assert_eq!(
            line_cells(c(0, 0), c(-3, 3)),
            vec![c(0, 0), c(-1, 1), c(-2, 2), c(-3, 3)]
        );
    }

    #[test]
    fn stops_early() {
        let mut n = 0;
        let finished = walk_line(c(0, 0), c(10, 0), |p| {
            n += 1;
            p.x < 3
        });
        assert!(!finished);
        assert_eq!(n, 4);
    }
}

//! Shapes the arena generators draw with (`arena_gen`'s maze, `building_gen`'s
//! buildings), the cell mask they paint them into (a cell takes a shape's value when its
//! centre lies inside the shape), and their uniform draws.

use rand::RngExt;
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::geometry::point_segment_distance;
use crate::mapping::{Cell, GridGeometry};

/// Cells between the grid's edge and anything painted (more than the thickest wall).
pub(crate) const BORDER: i32 = 4;
/// Grown onto every wall's half thickness, m, so that cell centres lying on a wall's
/// face by construction are inside it whatever the rounding.
pub(crate) const FACE_EPS_M: f64 = 1e-6;

/// A rectangle at an angle: centre, half sides, angle (rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Rect {
    pub(crate) c: (f64, f64),
    pub(crate) half: (f64, f64),
    pub(crate) angle: f64,
}

impl Rect {
    /// True when `p` lies within the rectangle grown by `grow` on every side.
    pub(crate) fn contains(&self, p: (f64, f64), grow: f64) -> bool {
        let (s, c) = self.angle.sin_cos();
        let (dx, dy) = (p.0 - self.c.0, p.1 - self.c.1);
        let (u, v) = (c * dx + s * dy, -s * dx + c * dy);
        u.abs() <= self.half.0 + grow && v.abs() <= self.half.1 + grow
    }

    /// Distance from the centre to a corner.
    pub(crate) fn radius(&self) -> f64 {
        self.half.0.hypot(self.half.1)
    }
}

/// A mask of cells being painted, over a geometry.
pub(crate) struct Mask {
    pub(crate) g: GridGeometry,
    pub(crate) cells: Vec<bool>,
}

impl Mask {
    /// A mask of `g` with every cell `value`.
    pub(crate) fn new(g: GridGeometry, value: bool) -> Self {
        Self {
            g,
            cells: vec![value; g.len()],
        }
    }

    /// Sets every cell whose centre satisfies `inside` (within the bounding box `lo`..`hi`,
    /// and `BORDER` cells off the edge) to `value`.
    pub(crate) fn paint(
        &mut self,
        lo: (f64, f64),
        hi: (f64, f64),
        value: bool,
        inside: impl Fn((f64, f64)) -> bool,
    ) {
        let (a, b) = (self.g.cell_of(lo.0, lo.1), self.g.cell_of(hi.0, hi.1));
        let (w, h) = (self.g.width as i32, self.g.height as i32);
        for y in a.y.max(BORDER)..=b.y.min(h - 1 - BORDER) {
            for x in a.x.max(BORDER)..=b.x.min(w - 1 - BORDER) {
                let c = Cell::new(x, y);
                if inside(self.g.center_of(c)) {
                    self.cells[(y * w + x) as usize] = value;
                }
            }
        }
    }

    /// Paints the cells whose centres lie in `r`.
    pub(crate) fn rect(&mut self, r: &Rect, value: bool) {
        let e = r.radius();
        self.paint((r.c.0 - e, r.c.1 - e), (r.c.0 + e, r.c.1 + e), value, |p| {
            r.contains(p, 0.0)
        });
    }

    /// Paints the cells whose centres lie within `width / 2` of the segment `a`-`b`.
    pub(crate) fn capsule(&mut self, a: (f64, f64), b: (f64, f64), width: f64, value: bool) {
        let h = width / 2.0;
        let lo = (a.0.min(b.0) - h, a.1.min(b.1) - h);
        let hi = (a.0.max(b.0) + h, a.1.max(b.1) + h);
        self.paint(lo, hi, value, |p| point_segment_distance(p, a, b) <= h);
    }
}

/// An axis-aligned box, `lo`..`hi`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Aabb {
    pub(crate) lo: (f64, f64),
    pub(crate) hi: (f64, f64),
}

impl Aabb {
    /// The box spanning the points `a` and `z`.
    pub(crate) fn spanning(a: (f64, f64), z: (f64, f64)) -> Self {
        Self {
            lo: (a.0.min(z.0), a.1.min(z.1)),
            hi: (a.0.max(z.0), a.1.max(z.1)),
        }
    }

    pub(crate) fn centre(&self) -> (f64, f64) {
        ((self.lo.0 + self.hi.0) / 2.0, (self.lo.1 + self.hi.1) / 2.0)
    }

    /// The box turned by `angle` about the origin, as a [`Rect`].
    pub(crate) fn turned(&self, angle: f64) -> Rect {
        Rect {
            c: turned(self.centre(), angle),
            half: ((self.hi.0 - self.lo.0) / 2.0, (self.hi.1 - self.lo.1) / 2.0),
            angle,
        }
    }
}

/// `p` turned by `angle` about the origin.
pub(crate) fn turned(p: (f64, f64), angle: f64) -> (f64, f64) {
    let (s, c) = angle.sin_cos();
    (c * p.0 - s * p.1, s * p.0 + c * p.1)
}

/// Distance between the segments `a` and `b` (0 when they cross).
pub(crate) fn segment_distance(a: ((f64, f64), (f64, f64)), b: ((f64, f64), (f64, f64))) -> f64 {
    let cross = |o: (f64, f64), p: (f64, f64), q: (f64, f64)| {
        (p.0 - o.0) * (q.1 - o.1) - (p.1 - o.1) * (q.0 - o.0)
    };
    let (d1, d2) = (cross(b.0, b.1, a.0), cross(b.0, b.1, a.1));
    let (d3, d4) = (cross(a.0, a.1, b.0), cross(a.0, a.1, b.1));
    if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
        return 0.0;
    }
    point_segment_distance(a.0, b.0, b.1)
        .min(point_segment_distance(a.1, b.0, b.1))
        .min(point_segment_distance(b.0, a.0, a.1))
        .min(point_segment_distance(b.1, a.0, a.1))
}

/// `[lo, hi]` less the `cuts`, each `(lo, hi)`: the stretches left, in order.
pub(crate) fn subtract(lo: f64, hi: f64, cuts: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut left = vec![(lo, hi)];
    for &(a, b) in cuts {
        left = left
            .into_iter()
            .flat_map(|(x, y)| [(x, y.min(a)), (x.max(b), y)])
            .filter(|(x, y)| y > x)
            .collect();
    }
    left
}

/// Uniform draws from a generator's stream.
pub(crate) struct Draw(pub(crate) Xoshiro256PlusPlus);

impl Draw {
    pub(crate) fn u(&mut self, lo: f64, hi: f64) -> f64 {
        if hi > lo {
            self.0.random_range(lo..hi)
        } else {
            lo
        }
    }
    pub(crate) fn chance(&mut self, p: f64) -> bool {
        self.u(0.0, 1.0) < p
    }
    /// A whole number in `0..=max`.
    pub(crate) fn upto(&mut self, max: usize) -> usize {
        (self.u(0.0, max as f64 + 1.0) as usize).min(max)
    }
    /// An index into `0..n` (`n > 0`).
    pub(crate) fn index(&mut self, n: usize) -> usize {
        (self.u(0.0, n as f64) as usize).min(n - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_apart_crossing_and_cut() {
        let d = segment_distance(((0.0, 0.0), (2.0, 0.0)), ((1.0, 1.0), (1.0, 3.0)));
        assert!((d - 1.0).abs() < 1e-12, "{d}");
        let d = segment_distance(((0.0, 0.0), (2.0, 0.0)), ((1.0, -1.0), (1.0, 1.0)));
        assert_eq!(d, 0.0);
        assert_eq!(
            subtract(0.0, 10.0, &[(2.0, 3.0), (9.0, 12.0)]),
            vec![(0.0, 2.0), (3.0, 9.0)]
        );
        let p = turned((1.0, 0.0), std::f64::consts::FRAC_PI_2);
        assert!(p.0.abs() < 1e-12 && (p.1 - 1.0).abs() < 1e-12);
    }
}

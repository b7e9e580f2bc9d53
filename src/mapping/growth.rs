//! A map that grows with the world. Before a scan goes in, the box around the robot and
//! its open beams' ends plus `margin_m` (what lies past an open beam is still to be
//! explored, so its frontier must not touch the edge), and around its hits plus a few
//! cells (the wall itself: behind a wall is nothing the robot reaches through it), must
//! lie on the grid; a side it overhangs grows by at least `step_m`, in whole cells so
//! every cell keeps its place in the world.
//! A side stops growing at `max_size_m`; beams beyond it are cut at the edge, counted,
//! and reported, so a world larger than the largest map never goes unsaid.

use serde::{Deserialize, Serialize};

use super::grid::GridGeometry;

/// When and how far the map grows.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapGrowth {
    /// Grow when an open beam's end (one that saw nothing) comes closer than this to
    /// the map's edge, m: far enough that frontiers never touch the edge. Default 1.0.
    pub margin_m: f64,
    /// The least a side grows by, m: few growths, each copying the map once. Default 4.0.
    pub step_m: f64,
    /// The largest width or height of the map, m. Default 50.0.
    pub max_size_m: f64,
}

impl Default for MapGrowth {
    fn default() -> Self {
        Self {
            margin_m: 1.0,
            step_m: 4.0,
            max_size_m: 50.0,
        }
    }
}

impl MapGrowth {
    /// Checks the values; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        crate::core::config_file::require_positive(&[
            ("margin_m", self.margin_m),
            ("step_m", self.step_m),
            ("max_size_m", self.max_size_m),
        ])
    }

    /// The box `(x0, y0, x1, y1)` a scan needs on the grid: `robot` and each open
    /// beam's end (`hit` false) grown by `margin_m`, each hit grown by `hit_margin_m`.
    pub fn required_box(
        &self,
        robot: (f64, f64),
        ends: impl IntoIterator<Item = ((f64, f64), bool)>,
        hit_margin_m: f64,
    ) -> (f64, f64, f64, f64) {
        let m = self.margin_m;
        let start = (robot.0 - m, robot.1 - m, robot.0 + m, robot.1 + m);
        ends.into_iter().fold(start, |b, ((x, y), hit)| {
            let r = if hit { hit_margin_m } else { m };
            (
                b.0.min(x - r),
                b.1.min(y - r),
                b.2.max(x + r),
                b.3.max(y + r),
            )
        })
    }

    /// Cells to add on the left, bottom, right and top of `g` so that the box
    /// `(x0, y0, x1, y1)` fits, within the largest size; `None` when it fits already.
    /// The second value is true when the largest size cut it short.
    pub fn cells_to_add(
        &self,
        g: &GridGeometry,
        bbox: (f64, f64, f64, f64),
    ) -> (Option<[usize; 4]>, bool) {
        let res = g.meters_per_cell;
        let cells = |m: f64| (m / res).ceil().max(0.0) as usize;
        let (x1g, y1g) = (
            g.origin_x + g.width as f64 * res,
            g.origin_y + g.height as f64 * res,
        );
        let need = [
            cells(g.origin_x - bbox.0),
            cells(g.origin_y - bbox.1),
            cells(bbox.2 - x1g),
            cells(bbox.3 - y1g),
        ];
        if need.iter().all(|&n| n == 0) {
            return (None, false);
        }
        let step = cells(self.step_m);
        let mut add = need.map(|n| if n == 0 { 0 } else { n.max(step) });
        let max = (self.max_size_m / res).floor() as usize;
        let mut cut = false;
        for (axis, len) in [(0, g.width), (1, g.height)] {
            let room = max.saturating_sub(len);
            let (lo, hi) = (add[axis], add[axis + 2]);
            if lo + hi > room {
                // Too little room for the step: the needed cells only, low side first.
                let lo_fit = need[axis].min(room);
                let hi_fit = need[axis + 2].min(room - lo_fit);
                cut |= lo_fit < need[axis] || hi_fit < need[axis + 2];
                add[axis] = lo_fit;
                add[axis + 2] = hi_fit;
            }
        }
        if add.iter().all(|&n| n == 0) {
            (None, cut)
        } else {
            (Some(add), cut)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::geometry;

    fn growth() -> MapGrowth {
        MapGrowth {
            margin_m: 0.5,
            step_m: 2.0,
            max_size_m: 20.0,
        }
    }

    #[test]
    fn open_beams_keep_the_margin_and_hits_only_theirs() {
        let b = growth().required_box((0.0, 0.0), [((3.0, 0.0), false), ((0.0, -4.0), true)], 0.1);
        assert_eq!(b, (-0.5, -4.1, 3.5, 0.5));
    }

    #[test]
    fn a_scan_inside_the_grid_grows_nothing() {
        let g = geometry(100, 100, 0.1, (-5.0, -5.0));
        assert_eq!(
            growth().cells_to_add(&g, (-5.0, -4.5, 5.0, 4.5)),
            (None, false)
        );
    }

    #[test]
    fn an_overhanging_side_grows_by_the_step_or_the_need() {
        let g = geometry(100, 100, 0.1, (-5.0, -5.0));
        // Right edge at 5 m: a box to 5.7 m needs 0.7 m, grows the 2 m step.
        assert_eq!(
            growth().cells_to_add(&g, (0.0, 0.0, 5.7, 1.0)),
            (Some([0, 0, 20, 0]), false)
        );
        // Below: a box to -9.54 m needs 4.54 m, more than the step.
        assert_eq!(
            growth().cells_to_add(&g, (0.0, -9.54, 1.0, 1.0)),
            (Some([0, 46, 0, 0]), false)
        );
    }

    #[test]
    fn the_largest_size_cuts_growth_and_says_so() {
        let g = geometry(190, 100, 0.1, (-5.0, -5.0));
        // 1 m of room is left in x; both sides want more.
        let (add, cut) = growth().cells_to_add(&g, (-7.5, 0.0, 16.5, 1.0));
        assert!(cut);
        let add = add.expect("some room is left");
        assert_eq!(add[0] + add[2], 10);
        // At the largest size nothing grows, and the cut is still reported.
        let full = geometry(200, 100, 0.1, (-5.0, -5.0));
        assert_eq!(
            growth().cells_to_add(&full, (-7.5, 0.0, 1.0, 1.0)),
            (None, true)
        );
    }
}

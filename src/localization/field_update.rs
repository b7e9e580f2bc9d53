//! Keeping the likelihood field in step with a map whose obstacle cells changed in one
//! place, without a distance transform of the whole map.
//!
//! The field stores `min(d, c)`, the distance to the nearest obstacle cut at `c =
//! max_distance_m`. Let `B` be the box of cells whose obstacle flag changed and `r =
//! ⌈c / res⌉` cells. A cell more than `r` cells from `B` (along x or y) is farther than
//! `c` from every change, so its cut distance cannot change: an obstacle added or removed
//! beyond `c` never decides a value under `c`. A cell within `B ± r` has every obstacle
//! within `c` of it inside `W = B ± 2r`, so the exact transform of `W` alone gives its
//! cut distance: below `c` the nearest obstacle is in `W`, and otherwise `W`'s distance
//! is at least the true one, also cut to `c`. The transform works in exact integer
//! squared cell distances, so the refreshed cells are bit-identical to a full rebuild
//! (tested on seeded random maps and edits).

use super::sensor_model::{SensorModel, SensorModelConfig};
use crate::mapping::distance_grid::distance_transform;
use crate::mapping::{GridGeometry, OccupancyGrid};

/// A box of cells, inclusive: `(x0, y0, x1, y1)`.
pub type CellBox = (usize, usize, usize, usize);

/// Brings `known` (a `width`-wide row-major grid of flags) up to `now`, in place, and
/// returns the box of cells that changed, or `None` when none did.
pub fn update_flags(
    width: usize,
    known: &mut [bool],
    now: impl IntoIterator<Item = bool>,
) -> Option<CellBox> {
    let mut bx: Option<CellBox> = None;
    for (i, (k, n)) in known.iter_mut().zip(now).enumerate() {
        if *k == n {
            continue;
        }
        *k = n;
        let (x, y) = (i % width, i / width);
        bx = Some(match bx {
            None => (x, y, x, y),
            Some((x0, y0, x1, y1)) => (x0.min(x), y0.min(y), x1.max(x), y1.max(y)),
        });
    }
    bx
}

impl SensorModel {
    /// Brings the likelihood field up to date with `map`, whose obstacle cells differ
    /// from the field's only inside `changed` (see the module doc). Returns false, doing
    /// nothing, for the report's model or a map of another geometry: the caller
    /// rebuilds those.
    pub fn refresh_field(
        &mut self,
        config: &SensorModelConfig,
        map: &OccupancyGrid,
        changed: CellBox,
    ) -> bool {
        let (
            Self::LikelihoodField {
                geometry,
                distance_m,
                corners,
                ..
            },
            SensorModelConfig::LikelihoodField(c),
        ) = (self, config)
        else {
            return false;
        };
        if *geometry != map.geometry {
            return false;
        }
        let g = *geometry;
        let (w, h) = (g.width, g.height);
        let (x0, y0, x1, y1) = changed;
        if x1 >= w || y1 >= h || x0 > x1 || y0 > y1 {
            return false;
        }
        let r = (c.max_distance_m / g.meters_per_cell).ceil() as usize;
        let grow = |lo: usize, hi: usize, by: usize, n: usize| {
            (lo.saturating_sub(by), (hi + by).min(n - 1))
        };
        // The window W = B ± 2r, transformed alone.
        let ((wx0, wx1), (wy0, wy1)) = (grow(x0, x1, 2 * r, w), grow(y0, y1, 2 * r, h));
        let sub = GridGeometry {
            origin_x: g.origin_x + wx0 as f64 * g.meters_per_cell,
            origin_y: g.origin_y + wy0 as f64 * g.meters_per_cell,
            width: wx1 - wx0 + 1,
            height: wy1 - wy0 + 1,
            meters_per_cell: g.meters_per_cell,
        };
        let threshold = c.occupied_threshold;
        let d = distance_transform(&sub, |i| {
            let (sx, sy) = (i % sub.width, i / sub.width);
            map.cells[(wy0 + sy) * w + wx0 + sx] > threshold
        });
        // The cells B ± r take W's cut distances.
        let cut = c.max_distance_m as f32;
        let ((ix0, ix1), (iy0, iy1)) = (grow(x0, x1, r, w), grow(y0, y1, r, h));
        for y in iy0..=iy1 {
            for x in ix0..=ix1 {
                distance_m[y * w + x] = d[(y - wy0) * sub.width + x - wx0].min(cut);
            }
        }
        // Cell k's corners read k, k + 1, k + w and k + w + 1 (k + 1 wraps to the next
        // row at the right edge, as in the full build): a changed cell j is read by the
        // corners of j, j - 1, j - w and j - w - 1.
        let at = |k: usize| distance_m.get(k).copied().unwrap_or(0.0);
        for y in iy0..=iy1 {
            let (first, last) = (y * w + ix0, y * w + ix1);
            for back in [0, w] {
                let Some(hi) = last.checked_sub(back) else {
                    continue;
                };
                for k in first.saturating_sub(back + 1)..=hi {
                    corners[k] = [at(k), at(k + 1), at(k + w), at(k + w + 1)];
                }
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::geometry;
    use rand::{RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn field(m: &SensorModel) -> (&[f32], &[[f32; 4]]) {
        match m {
            SensorModel::LikelihoodField {
                distance_m,
                corners,
                ..
            } => (distance_m, corners),
            SensorModel::Report { .. } => unreachable!("a field"),
        }
    }

    #[test]
    fn refreshing_where_obstacles_changed_equals_a_full_rebuild() {
        let config = SensorModelConfig::default();
        let threshold = config.occupied_threshold();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        for case in 0..40 {
            let (w, h) = (rng.random_range(1..70), rng.random_range(1..70));
            let mut map = OccupancyGrid::new(geometry(w, h, 0.05, (-1.0, -0.5)));
            for c in map.cells.iter_mut() {
                if rng.random::<f64>() < 0.05 {
                    *c = 100;
                }
            }
            let mut model = SensorModel::build(&config, &map);
            for _ in 0..5 {
                let mut flags: Vec<bool> = map.cells.iter().map(|&c| c > threshold).collect();
                // A few cells flipped in one neighbourhood (a scan's new walls), or
                // anywhere.
                let (cx, cy) = (rng.random_range(0..w), rng.random_range(0..h));
                let spread = rng.random_range(1..=w.max(h));
                for _ in 0..rng.random_range(1..8) {
                    let x = (cx + rng.random_range(0..spread)).min(w - 1);
                    let y = (cy + rng.random_range(0..spread)).min(h - 1);
                    let c = &mut map.cells[y * w + x];
                    *c = if *c > threshold { -100 } else { 100 };
                }
                let full = SensorModel::build(&config, &map);
                match update_flags(w, &mut flags, map.cells.iter().map(|&c| c > threshold)) {
                    Some(b) => assert!(model.refresh_field(&config, &map, b)),
                    None => {}
                }
                let (d, c) = field(&model);
                let (fd, fc) = field(&full);
                assert!(
                    d.iter().zip(fd).all(|(a, b)| a.to_bits() == b.to_bits()),
                    "case {case}: distances differ"
                );
                assert_eq!(c, fc, "case {case}: corners differ");
            }
        }
    }

    #[test]
    fn the_changed_box_spans_every_difference() {
        let mut known = vec![false; 12];
        let mut b = known.clone();
        assert_eq!(update_flags(4, &mut known, b.clone()), None);
        b[5] = true; // (1, 1)
        b[11] = true; // (3, 2)
        assert_eq!(update_flags(4, &mut known, b.clone()), Some((1, 1, 3, 2)));
        assert_eq!(known, b, "brought up to date");
        assert_eq!(update_flags(4, &mut known, b), None);
    }

    #[test]
    fn the_report_model_and_other_geometries_are_left_to_a_rebuild() {
        let map = OccupancyGrid::new(geometry(8, 8, 0.05, (0.0, 0.0)));
        let report = SensorModelConfig::Report(Default::default());
        let mut m = SensorModel::build(&report, &map);
        assert!(!m.refresh_field(&report, &map, (0, 0, 1, 1)));
        let config = SensorModelConfig::default();
        let mut m = SensorModel::build(&config, &map);
        let other = OccupancyGrid::new(geometry(9, 8, 0.05, (0.0, 0.0)));
        assert!(!m.refresh_field(&config, &other, (0, 0, 1, 1)));
    }
}

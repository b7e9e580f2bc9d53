//! Exact Euclidean distance transform: for every cell, the distance in metres from its
//! centre to the centre of the nearest obstacle cell.
//!
//! Felzenszwalb & Huttenlocher, "Distance Transforms of Sampled Functions" (2012): the
//! squared distance `D(p) = min_q (|p - q|^2 + f(q))`, `f = 0` on obstacles and infinity
//! elsewhere, is separable; a 1-D pass over columns then one over rows, each computing
//! the lower envelope of parabolas in O(n), gives the exact 2-D transform in O(cells).
//! Used by the likelihood-field sensor model (obstacles = occupied cells) and by the
//! planner (obstacles = occupied or unknown cells).

use super::grid::GridGeometry;

/// A large finite stand-in for infinity that keeps the parabola arithmetic exact in f64.
const FAR: f64 = 1e20;

/// Squared distances of a 1-D sampled function (in place), using scratch buffers.
fn edt_1d(f: &mut [f64], v: &mut [usize], z: &mut [f64], d: &mut [f64]) {
    let n = f.len();
    if n == 0 {
        return;
    }
    let mut k = 0usize;
    v[0] = 0;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in 1..n {
        let fq = f[q] + (q * q) as f64;
        loop {
            let p = v[k];
            let s = (fq - (f[p] + (p * p) as f64)) / (2.0 * (q as f64 - p as f64));
            if s <= z[k] && k > 0 {
                k -= 1;
                continue;
            }
            if s <= z[k] {
                // k == 0 and the new parabola dominates everywhere: replace it.
                v[0] = q;
                z[0] = f64::NEG_INFINITY;
                z[1] = f64::INFINITY;
                break;
            }
            k += 1;
            v[k] = q;
            z[k] = s;
            z[k + 1] = f64::INFINITY;
            break;
        }
    }
    k = 0;
    for (q, out) in d.iter_mut().enumerate().take(n) {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        let dq = q as f64 - p as f64;
        *out = dq * dq + f[p];
    }
    f.copy_from_slice(&d[..n]);
}

/// Squared distance, in cells², from each cell to the nearest cell for which
/// `is_obstacle(index)` holds (0 on obstacles; `u32::MAX` everywhere when there is none).
/// Exact integers, so callers can tabulate any function of the distance.
pub fn squared_cell_distances(
    geometry: &GridGeometry,
    is_obstacle: impl Fn(usize) -> bool,
) -> Vec<u32> {
    let (w, h) = (geometry.width, geometry.height);
    let mut sq: Vec<f64> = (0..w * h)
        .map(|i| if is_obstacle(i) { 0.0 } else { FAR })
        .collect();
    let n = w.max(h);
    let (mut f, mut v, mut z, mut d) = (
        vec![0.0; n],
        vec![0usize; n],
        vec![0.0; n + 1],
        vec![0.0; n],
    );
    // Columns.
    for x in 0..w {
        for y in 0..h {
            f[y] = sq[y * w + x];
        }
        edt_1d(&mut f[..h], &mut v, &mut z, &mut d);
        for y in 0..h {
            sq[y * w + x] = f[y];
        }
    }
    // Rows.
    for y in 0..h {
        let row = &mut sq[y * w..(y + 1) * w];
        f[..w].copy_from_slice(row);
        edt_1d(&mut f[..w], &mut v, &mut z, &mut d);
        row.copy_from_slice(&f[..w]);
    }
    sq.into_iter()
        .map(|s| if s >= FAR / 2.0 { u32::MAX } else { s as u32 })
        .collect()
}

/// Distance in metres from each cell to the nearest cell for which `is_obstacle(index)`
/// holds (0 on obstacles). With no obstacle at all every cell gets `f32::INFINITY`.
pub fn distance_transform(
    geometry: &GridGeometry,
    is_obstacle: impl Fn(usize) -> bool,
) -> Vec<f32> {
    let res = geometry.meters_per_cell;
    squared_cell_distances(geometry, is_obstacle)
        .into_iter()
        .map(|s| {
            if s == u32::MAX {
                f32::INFINITY
            } else {
                ((s as f64).sqrt() * res) as f32
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::geometry;

    fn geom(w: usize, h: usize, res: f64) -> GridGeometry {
        geometry(w, h, res, (0.0, 0.0))
    }

    /// Brute force: the minimum over all obstacles.
    fn brute(g: &GridGeometry, obst: &[bool]) -> Vec<f32> {
        (0..g.len())
            .map(|i| {
                let (x, y) = ((i % g.width) as f64, (i / g.width) as f64);
                let mut best = f64::INFINITY;
                for (j, &o) in obst.iter().enumerate() {
                    if o {
                        let (u, v) = ((j % g.width) as f64, (j / g.width) as f64);
                        best = best.min(((x - u).powi(2) + (y - v).powi(2)).sqrt());
                    }
                }
                (best * g.meters_per_cell) as f32
            })
            .collect()
    }

    #[test]
    fn matches_brute_force_on_scattered_obstacles() {
        let g = geom(17, 11, 0.05);
        let obst: Vec<bool> = (0..g.len())
            .map(|i| (i * 7919) % 23 == 0 || i == 60)
            .collect();
        let fast = distance_transform(&g, |i| obst[i]);
        let slow = brute(&g, &obst);
        for (a, b) in fast.iter().zip(&slow) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
    }

    #[test]
    fn single_obstacle_and_none() {
        let g = geom(5, 5, 0.1);
        let d = distance_transform(&g, |i| i == 12);
        assert_eq!(d[12], 0.0);
        assert!((d[0] - (8.0f32).sqrt() * 0.1).abs() < 1e-6);
        assert!((d[14] - 0.2).abs() < 1e-6);
        let none = distance_transform(&g, |_| false);
        assert!(none.iter().all(|v| v.is_infinite()));
    }
}

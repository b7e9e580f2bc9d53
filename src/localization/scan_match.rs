//! Scan-to-map refinement of the filter's estimate (`Estimate` stage, SLAM): a few
//! Gauss-Newton steps that bring the scan's endpoints onto the map's walls, starting
//! from the weighed particle mean.
//!
//! Hector SLAM's matcher (Kohlbrecher et al., "A Flexible and Scalable SLAM System with
//! Full 3D Motion Estimation", SSRR 2011), on the likelihood field's distance grid
//! instead of an occupancy gradient: with `pᵢ = T(x) eᵢ` beam `i`'s endpoint in the
//! world and `D` the distance to the nearest obstacle, bilinear between cell centres,
//! each beam's residual is `rᵢ = max(D(pᵢ) - res/2, 0)` (the distance to the obstacle
//! cell's square, as the sensor model measures it), and a step solves
//! `(Σ JᵢᵀJᵢ) δ = -Σ Jᵢᵀ rᵢ` with `Jᵢ = ∇D(pᵢ) ∂pᵢ/∂x`. Beams farther than
//! `inlier_distance_m` from any obstacle (something new, or unmapped) are left out. The
//! result is kept only when it lowers the sum of squares and stays within
//! `max_correction_m` / `max_correction_rad` of the start: the match refines the
//! filter, it does not replace it.

use serde::{Deserialize, Serialize};

use crate::geometry::{Pose2, wrap_angle};
use crate::mapping::GridGeometry;

/// Parameters of the refinement.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScanMatchConfig {
    /// Gauss-Newton steps at most. Default 10.
    pub iterations: u32,
    /// Beams whose endpoint is farther than this from every obstacle are left out, m.
    /// Default 0.15.
    pub inlier_distance_m: f64,
    /// Largest position correction kept, m. Default 0.05.
    pub max_correction_m: f64,
    /// Largest heading correction kept, rad. Default 0.05.
    pub max_correction_rad: f64,
    /// Fewest inlier beams to match at all. Default 20.
    pub min_beams: usize,
}

impl Default for ScanMatchConfig {
    fn default() -> Self {
        Self {
            iterations: 10,
            inlier_distance_m: 0.15,
            max_correction_m: 0.05,
            max_correction_rad: 0.05,
            min_beams: 20,
        }
    }
}

impl ScanMatchConfig {
    /// Checks the values; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        crate::core::config_file::require_positive(&[
            ("inlier_distance_m", self.inlier_distance_m),
            ("max_correction_m", self.max_correction_m),
            ("max_correction_rad", self.max_correction_rad),
        ])?;
        if self.iterations == 0 || self.min_beams < 3 {
            return Err("iterations must be at least 1 and min_beams at least 3".into());
        }
        Ok(())
    }
}

/// Whether the estimate is refined by matching the scan to the map.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum Refinement {
    /// The weighed particle mean is the estimate (default).
    #[default]
    Off,
    /// The mean refined by Gauss-Newton scan-to-map matching; the particles are moved
    /// by the correction, so the filter goes on from the refined pose.
    ScanToMap(ScanMatchConfig),
}

/// The distance grid the match descends: per cell centre, the distance to the nearest
/// obstacle cell centre, m (the likelihood field's, cut at its `max_distance_m`).
#[derive(Clone, Copy, Debug)]
pub struct DistanceField<'a> {
    /// Grid placement.
    pub geometry: &'a GridGeometry,
    /// Row-major distances.
    pub distance_m: &'a [f32],
}

impl DistanceField<'_> {
    /// `D` and its gradient at world point `(x, y)`, bilinear between the four nearest
    /// cell centres; `None` off the grid's inner cells.
    fn at(&self, x: f64, y: f64) -> Option<(f64, f64, f64)> {
        let g = self.geometry;
        let res = g.meters_per_cell;
        let u = (x - g.origin_x) / res - 0.5;
        let v = (y - g.origin_y) / res - 0.5;
        if !(u >= 0.0 && v >= 0.0 && u < g.width as f64 - 1.0 && v < g.height as f64 - 1.0) {
            return None;
        }
        let (i, j) = (u.floor() as usize, v.floor() as usize);
        let (tx, ty) = (u - i as f64, v - j as f64);
        let k = j * g.width + i;
        let d = |k: usize| f64::from(self.distance_m[k]);
        let (d00, d10, d01, d11) = (d(k), d(k + 1), d(k + g.width), d(k + g.width + 1));
        let value = (1.0 - ty) * (d00 + (d10 - d00) * tx) + ty * (d01 + (d11 - d01) * tx);
        let gx = ((1.0 - ty) * (d10 - d00) + ty * (d11 - d01)) / res;
        let gy = ((1.0 - tx) * (d01 - d00) + tx * (d11 - d10)) / res;
        Some((value, gx, gy))
    }
}

/// Sum of squared residuals of `ends` (robot frame, m) from `pose`, and the Gauss-Newton
/// normal equations `(H, b)` there; with the number of inlier beams.
fn normal_equations(
    field: &DistanceField<'_>,
    ends: &[(f64, f64)],
    pose: &Pose2,
    cfg: &ScanMatchConfig,
) -> (f64, [[f64; 3]; 3], [f64; 3], usize) {
    let half = 0.5 * field.geometry.meters_per_cell;
    let (s, c) = pose.theta.sin_cos();
    let (mut cost, mut h, mut b, mut n) = (0.0, [[0.0; 3]; 3], [0.0; 3], 0);
    for &(ex, ey) in ends {
        let (x, y) = (pose.x + c * ex - s * ey, pose.y + s * ex + c * ey);
        let Some((d, gx, gy)) = field.at(x, y) else {
            continue;
        };
        if d > cfg.inlier_distance_m {
            continue;
        }
        n += 1;
        let r = d - half;
        if r <= 0.0 {
            continue; // inside the obstacle cell's square: fits, and no gradient
        }
        let j = [gx, gy, gx * (-s * ex - c * ey) + gy * (c * ex - s * ey)];
        cost += r * r;
        for a in 0..3 {
            b[a] += j[a] * r;
            for (q, jq) in j.iter().enumerate() {
                h[a][q] += j[a] * jq;
            }
        }
    }
    (cost, h, b, n)
}

/// Solves the 3 x 3 system `h x = rhs` by Cramer's rule; `None` when singular.
fn solve3(h: &[[f64; 3]; 3], rhs: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(h);
    if !(d.abs() > 1e-12) {
        return None;
    }
    Some(std::array::from_fn(|col| {
        let mut m = *h;
        for (row, r) in m.iter_mut().enumerate() {
            r[col] = rhs[row];
        }
        det(&m) / d
    }))
}

/// The pose from which `ends` (hit beams' endpoints, robot frame, m) fit `field` best
/// near `start`, or `None` when the match is not to be trusted (too few beams near
/// walls, a singular system, no improvement, or a correction past the limits).
pub fn refine_pose(
    field: &DistanceField<'_>,
    ends: &[(f64, f64)],
    start: Pose2,
    cfg: &ScanMatchConfig,
) -> Option<Pose2> {
    let (start_cost, ..) = normal_equations(field, ends, &start, cfg);
    let mut pose = start;
    let mut cost = start_cost;
    for _ in 0..cfg.iterations {
        let (c, h, b, n) = normal_equations(field, ends, &pose, cfg);
        if n < cfg.min_beams {
            return None;
        }
        cost = c;
        let Some(step) = solve3(&h, [-b[0], -b[1], -b[2]]) else {
            break;
        };
        let next = Pose2::new(
            pose.x + step[0],
            pose.y + step[1],
            wrap_angle(pose.theta + step[2]),
        );
        let (next_cost, ..) = normal_equations(field, ends, &next, cfg);
        if !(next_cost < cost) {
            break;
        }
        (pose, cost) = (next, next_cost);
        if step[0].hypot(step[1]) < 1e-4 && step[2].abs() < 1e-4 {
            break;
        }
    }
    let moved = (pose.x - start.x).hypot(pose.y - start.y);
    let turned = wrap_angle(pose.theta - start.theta).abs();
    (cost < start_cost && moved <= cfg.max_correction_m && turned <= cfg.max_correction_rad)
        .then_some(pose)
}

/// Moves the particles rigidly so that `from` lands on `to`: each is turned about
/// `from` by the heading change and carried with it.
pub fn shift_particles(p: &mut super::Particles, from: &Pose2, to: &Pose2) {
    let dt = wrap_angle(to.theta - from.theta);
    let (s, c) = dt.sin_cos();
    for k in 0..p.len() {
        let (dx, dy) = (p.x[k] - from.x, p.y[k] - from.y);
        p.x[k] = to.x + c * dx - s * dy;
        p.y[k] = to.y + s * dx + c * dy;
        p.theta[k] = wrap_angle(p.theta[k] + dt);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::distance_grid::distance_transform;

    /// A 2 m x 2 m room of 0.05 m cells with walls one cell thick on its border, an
    /// inner wall along x = 1.25 m (half the height) and a box at (0.5, 1.5): enough
    /// structure to fix x, y and heading.
    fn room() -> (GridGeometry, Vec<f32>) {
        let g = GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            width: 40,
            height: 40,
            meters_per_cell: 0.05,
        };
        let wall = |i: usize| {
            let (x, y) = (i % 40, i / 40);
            x == 0
                || y == 0
                || x == 39
                || y == 39
                || (x == 25 && y < 20)
                || (9..12).contains(&x) && (29..32).contains(&y)
        };
        let d = distance_transform(&g, wall)
            .into_iter()
            .map(|d| d.min(0.5))
            .collect();
        (g, d)
    }

    /// Endpoints seen from `truth`: the wall faces hit by rays every 2 degrees, found by
    /// stepping along each ray until the distance grid says it is in a wall cell.
    fn scan_from(g: &GridGeometry, d: &[f32], truth: Pose2) -> Vec<(f64, f64)> {
        (0..180)
            .filter_map(|k| {
                let a = f64::from(k) * 2f64.to_radians();
                let mut r = 0.0;
                while r < 3.0 {
                    let (x, y) = (
                        truth.x + r * (truth.theta + a).cos(),
                        truth.y + r * (truth.theta + a).sin(),
                    );
                    let c = g.cell_of(x, y);
                    let i = g.index(c)?;
                    if d[i] == 0.0 {
                        return Some((r * a.cos(), r * a.sin()));
                    }
                    r += 0.002;
                }
                None
            })
            .collect()
    }

    /// The pose both tests take their scan from, (0.8, 0.9, 0.3), and that scan.
    fn scan_at_truth(g: &GridGeometry, d: &[f32]) -> (Pose2, Vec<(f64, f64)>) {
        let truth = Pose2::new(0.8, 0.9, 0.3);
        (truth, scan_from(g, d, truth))
    }

    #[test]
    fn an_offset_start_is_brought_back_to_the_pose_the_scan_was_taken_from() {
        // Arrange: a scan from (0.8, 0.9, 0.3), and a start 3 cm and 2 degrees off.
        let (g, d) = room();
        let field = DistanceField {
            geometry: &g,
            distance_m: &d,
        };
        let (truth, ends) = scan_at_truth(&g, &d);
        let start = Pose2::new(0.83, 0.88, 0.3 + 2f64.to_radians());
        // Act
        let p = refine_pose(&field, &ends, start, &ScanMatchConfig::default()).unwrap();
        // Assert: within 1 cm and a third of a degree (the endpoints are quantised to
        // 2 mm steps along each ray), much nearer than the start.
        assert!((p.x - truth.x).hypot(p.y - truth.y) < 0.01, "{p:?}");
        assert!(wrap_angle(p.theta - truth.theta).abs() < 0.006, "{p:?}");
    }

    #[test]
    fn a_correction_past_the_limit_or_too_few_beams_is_refused() {
        // Arrange: a start 3 cm off, with a position limit of 1 cm; then two beams only.
        let (g, d) = room();
        let field = DistanceField {
            geometry: &g,
            distance_m: &d,
        };
        let (_truth, ends) = scan_at_truth(&g, &d);
        let start = Pose2::new(0.83, 0.9, 0.3);
        let strict = ScanMatchConfig {
            max_correction_m: 0.01,
            ..ScanMatchConfig::default()
        };
        // Act / Assert
        assert_eq!(refine_pose(&field, &ends, start, &strict), None);
        assert_eq!(
            refine_pose(&field, &ends[..2], start, &ScanMatchConfig::default()),
            None
        );
        // A beam off the grid is left out rather than read out of bounds.
        let mut far = ends.clone();
        far.push((50.0, 0.0));
        assert!(refine_pose(&field, &far, start, &ScanMatchConfig::default()).is_some());
    }

    #[test]
    fn particles_follow_the_correction_rigidly() {
        // Arrange: two particles, at the estimate and 1 m ahead of it.
        let mut p = crate::localization::Particles::at_pose(2, Pose2::new(1.0, 1.0, 0.0));
        p.x[1] = 2.0;
        // Act: the estimate moves 0.1 m in y and turns a quarter turn.
        let to = Pose2::new(1.0, 1.1, std::f64::consts::FRAC_PI_2);
        shift_particles(&mut p, &Pose2::new(1.0, 1.0, 0.0), &to);
        // Assert: the first sits on the new estimate, the second 1 m ahead of it.
        assert!((p.x[0] - 1.0).abs() < 1e-12 && (p.y[0] - 1.1).abs() < 1e-12);
        assert!((p.x[1] - 1.0).abs() < 1e-12 && (p.y[1] - 2.1).abs() < 1e-12);
        assert!((p.theta[1] - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn config_rejects_bad_values_and_unknown_keys() {
        assert!(ScanMatchConfig::default().validate().is_ok());
        let zero = ScanMatchConfig {
            iterations: 0,
            ..ScanMatchConfig::default()
        };
        assert!(zero.validate().is_err());
        let neg = ScanMatchConfig {
            max_correction_m: -0.1,
            ..ScanMatchConfig::default()
        };
        assert!(neg.validate().is_err());
        assert!(ron::from_str::<ScanMatchConfig>("(iterations: 5, typo: 1)").is_err());
        let on: Refinement = ron::from_str("ScanToMap((iterations: 5))").unwrap();
        assert_eq!(
            on,
            Refinement::ScanToMap(ScanMatchConfig {
                iterations: 5,
                ..ScanMatchConfig::default()
            })
        );
    }
}

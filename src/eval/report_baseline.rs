//! A faithful single-thread port of the report's particle filter step, kept as the
//! speed baseline of `botlab bench particles` (it is not used by the stack).
//!
//! Per scan: the report's action model (rotate, translate, rotate with std factors
//! 0.01 / 0.05 / 0.01); Algorithm 2's sensor model, where each beam is ray-cast from the
//! particle in fixed 0.025 m steps until it meets an occupied cell (or the maximum
//! range), and scores `1 / |cast - measured|`, summed over the beams; weights
//! normalised linearly; low-variance resampling; the weighted-mean estimate. Plain loops
//! over an array of structures, trigonometry in the inner loop, as the report wrote it.
//!
//! [`Trig::PerStep`] evaluates that trigonometry at every ray step, as the report's C++
//! runs (GCC keeps `cos`/`sin` calls in place under its default `-fmath-errno`). LLVM
//! instead hoists the loop-invariant calls out of the ray loop, so the same Rust code
//! compiled plainly is the "trigonometry hoisted" variant: [`Trig::Hoisted`].

use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};

use crate::geometry::{Pose2, wrap_angle};
use crate::localization::motion_model::RtrMotion;
use crate::mapping::OccupancyGrid;
use crate::sensor::scan_points::ScanPoints;

/// Ray-march step of Algorithm 2, m.
pub const STEP_M: f64 = 0.025;

/// Where the ray direction's trigonometry is evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Trig {
    /// At every ray step, as the report's code executes (the literal port).
    PerStep,
    /// Once per beam, where the compiler hoists it.
    Hoisted,
}

/// One particle as the report kept it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BaselineParticle {
    /// Pose.
    pub pose: Pose2,
    /// Weight.
    pub weight: f64,
}

/// The report's filter state.
#[derive(Clone, Debug, Default)]
pub struct BaselineFilter {
    /// The particles.
    pub particles: Vec<BaselineParticle>,
}

impl BaselineFilter {
    /// `n` particles at `pose`.
    pub fn new(n: usize, pose: Pose2) -> Self {
        Self {
            particles: vec![
                BaselineParticle {
                    pose,
                    weight: 1.0 / n.max(1) as f64
                };
                n
            ],
        }
    }

    /// One full step: action model, sensor model, resampling, estimate; rays are cast up
    /// to `max_range_m`. Returns the estimate and the number of ray steps taken.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        trig: Trig,
        from: &Pose2,
        to: &Pose2,
        scan: &ScanPoints,
        map: &OccupancyGrid,
        max_range_m: f64,
        rng: &mut impl Rng,
    ) -> (Pose2, u64) {
        // Two compiled copies: a run-time test inside the loop would itself stop the
        // compiler from hoisting.
        match trig {
            Trig::PerStep => self.step_with::<true>(from, to, scan, map, max_range_m, rng),
            Trig::Hoisted => self.step_with::<false>(from, to, scan, map, max_range_m, rng),
        }
    }

    fn step_with<const PER_STEP: bool>(
        &mut self,
        from: &Pose2,
        to: &Pose2,
        scan: &ScanPoints,
        map: &OccupancyGrid,
        max_range_m: f64,
        rng: &mut impl Rng,
    ) -> (Pose2, u64) {
        let m = RtrMotion::between(from, to, 1e-4);
        if !m.is_still(1e-4) {
            for p in &mut self.particles {
                let n = |rng: &mut _| -> f64 { StandardNormal.sample(rng) };
                let rot1 = m.rot1 + 0.01 * m.rot1.abs() * n(rng);
                let trans = m.trans + 0.05 * m.trans.abs() * n(rng);
                let rot2 = m.rot2 + 0.01 * m.rot2.abs() * n(rng);
                p.pose.x += trans * (p.pose.theta + rot1).cos();
                p.pose.y += trans * (p.pose.theta + rot1).sin();
                p.pose.theta = wrap_angle(p.pose.theta + rot1 + rot2);
            }
        }
        let mut steps = 0u64;
        let mut total = 0.0;
        for p in &mut self.particles {
            let mut score = 0.0;
            for i in 0..scan.len() {
                // The beam's origin and direction in the world, from this particle.
                let (s, c) = p.pose.theta.sin_cos();
                let ox = p.pose.x + c * scan.origin_x[i] - s * scan.origin_y[i];
                let oy = p.pose.y + s * scan.origin_x[i] + c * scan.origin_y[i];
                let a = p.pose.theta + scan.angle[i];
                let mut d = 0.0;
                while d < max_range_m {
                    steps += 1;
                    // An opaque copy keeps the trigonometry below in the loop.
                    let a = if PER_STEP { std::hint::black_box(a) } else { a };
                    if map
                        .at_world(ox + d * a.cos(), oy + d * a.sin())
                        .is_some_and(|v| v > 0)
                    {
                        break;
                    }
                    d += STEP_M;
                }
                score += 1.0 / (d - scan.range[i]).abs().max(1e-3);
            }
            p.weight = score;
            total += score;
        }
        for p in &mut self.particles {
            p.weight /= total;
        }
        // Low-variance resampling.
        let n = self.particles.len();
        let r: f64 = rng.random::<f64>() / n as f64;
        let (mut c, mut i) = (self.particles[0].weight, 0);
        let mut next = Vec::with_capacity(n);
        for k in 0..n {
            let u = r + k as f64 / n as f64;
            while u > c && i + 1 < n {
                i += 1;
                c += self.particles[i].weight;
            }
            next.push(BaselineParticle {
                pose: self.particles[i].pose,
                weight: 1.0 / n as f64,
            });
        }
        self.particles = next;
        let (mut x, mut y, mut sn, mut cs) = (0.0, 0.0, 0.0, 0.0);
        for p in &self.particles {
            x += p.weight * p.pose.x;
            y += p.weight * p.pose.y;
            sn += p.weight * p.pose.theta.sin();
            cs += p.weight * p.pose.theta.cos();
        }
        (Pose2::new(x, y, sn.atan2(cs)), steps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{draw, grid_from_rows, seeded};
    use crate::sensor::{Beam, Scan};

    #[test]
    fn a_still_robot_stays_put_and_rays_stop_at_walls() {
        // A wall 1 m ahead; one beam measuring it.
        let map = grid_from_rows(
            &draw(40, 10, |x, _| if x == 30 { '#' } else { '?' }),
            (0.0, 0.0),
        );
        let start = Pose2::new(0.5, 0.25, 0.0);
        let scan = Scan {
            time_s: 0.0,
            beams: vec![Beam {
                range_m: 1.0,
                angle_rad: 0.0,
                dt_s: 0.0,
            }],
        };
        let pts = ScanPoints::new(&scan, 0.15, 5.0, 1, |_| Pose2::default());
        let mut f = BaselineFilter::new(10, start);
        let mut rng = seeded(1);
        for trig in [Trig::PerStep, Trig::Hoisted] {
            let (est, steps) = f.step(trig, &start, &start, &pts, &map, 5.0, &mut rng);
            assert!(est.distance(&start) < 1e-12);
            // Each of the 10 rays marches 1.0 / 0.025 = 40 steps, plus the one that hits.
            assert_eq!(steps, 10 * 41);
        }
    }
}

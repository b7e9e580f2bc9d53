//! Uniform poses over the free space of a map: the particles of a global start and of
//! augmented MCL's random injection.
//!
//! Free space is every cell the map knows to be free (log odds < 0) whose centre is at
//! least `clearance_m` from the centre of the nearest occupied cell (log odds > 0), so
//! no particle sits inside a wall or where the robot's disc could not be. A pose is a
//! free cell drawn uniformly, a position uniform inside that cell and a heading uniform
//! in (-π, π]: uniform in area and heading over the free space.

use rand::{Rng, RngExt};

use super::particles::Particles;
use crate::geometry::{Pose2, wrap_angle};
use crate::mapping::distance_grid::distance_transform;
use crate::mapping::{GridGeometry, OccupancyGrid};

/// The free cells of a map, ready for sampling.
#[derive(Clone, Debug, PartialEq)]
pub struct FreeSpace {
    geometry: GridGeometry,
    /// Indices of the free cells, row-major.
    cells: Vec<usize>,
}

impl FreeSpace {
    /// The free space of `map` for a robot needing `clearance_m` to the walls.
    pub fn new(map: &OccupancyGrid, clearance_m: f64) -> Self {
        let d = distance_transform(&map.geometry, |i| map.cells[i] > 0);
        let cells = (0..map.cells.len())
            .filter(|&i| map.cells[i] < 0 && d[i] as f64 >= clearance_m)
            .collect();
        Self {
            geometry: map.geometry,
            cells,
        }
    }

    /// Number of free cells.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// True when the map has no free cell.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// Free area, m².
    pub fn area_m2(&self) -> f64 {
        self.cells.len() as f64 * self.geometry.meters_per_cell.powi(2)
    }

    /// One uniform pose; `None` when there is no free cell.
    pub fn sample(&self, rng: &mut impl Rng) -> Option<Pose2> {
        if self.cells.is_empty() {
            return None;
        }
        let i = self.cells[rng.random_range(0..self.cells.len())];
        let (x0, y0) = self.geometry.corner_of(self.geometry.cell_at(i));
        let res = self.geometry.meters_per_cell;
        let (u, v, t): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
        Some(Pose2::new(
            x0 + u * res,
            y0 + v * res,
            wrap_angle((2.0 * t - 1.0) * std::f64::consts::PI),
        ))
    }

    /// Augmented MCL's injection: each particle is, with probability `p`, replaced by a
    /// uniform pose. Marks the replaced ones in `mask` (sized to the set); returns how
    /// many. One uniform per particle and a pose's draws for each replaced one.
    pub fn inject(
        &self,
        particles: &mut Particles,
        p: f64,
        rng: &mut impl Rng,
        mask: &mut Vec<bool>,
    ) -> usize {
        mask.resize(particles.len(), false);
        let mut n = 0;
        for i in 0..particles.len() {
            let u: f64 = rng.random();
            if u < p
                && let Some(pose) = self.sample(rng)
            {
                (particles.x[i], particles.y[i], particles.theta[i]) = (pose.x, pose.y, pose.theta);
                mask[i] = true;
                n += 1;
            }
        }
        n
    }

    /// A re-seed: appends `n` uniform poses, marks them in `mask`, and sets all weights
    /// equal (the next scan weighs old and new alike).
    pub fn add_uniform(
        &self,
        particles: &mut Particles,
        n: usize,
        rng: &mut impl Rng,
        mask: &mut Vec<bool>,
    ) {
        let extra = self.particles(n, rng);
        particles.x.extend_from_slice(&extra.x);
        particles.y.extend_from_slice(&extra.y);
        particles.theta.extend_from_slice(&extra.theta);
        particles.weight.resize(particles.x.len(), 0.0);
        particles.reset_weights();
        mask.resize(particles.len(), true);
    }

    /// `n` uniform particles, equal weights (empty when there is no free cell).
    pub fn particles(&self, n: usize, rng: &mut impl Rng) -> Particles {
        let mut p = Particles::default();
        for _ in 0..n {
            let Some(pose) = self.sample(rng) else {
                break;
            };
            p.x.push(pose.x);
            p.y.push(pose.y);
            p.theta.push(pose.theta);
        }
        p.weight = vec![1.0 / p.x.len().max(1) as f64; p.x.len()];
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{drawn_grid, seeded};
    use crate::mapping::Cell;

    /// 10 x 6 cells of 0.1 m: a wall ring, free inside except an unknown cell at (2, 2).
    fn map() -> OccupancyGrid {
        #[rustfmt::skip]
        let rows = [
            "##########",
            "#........#",
            "#........#",
            "#.?......#",
            "#........#",
            "##########",
        ];
        drawn_grid(&rows, 0.1, (-0.5, 0.0))
    }

    #[test]
    fn samples_stay_in_free_cells_with_clearance_and_cover_them() {
        let m = map();
        // Clearance 0.15 m: only cells two or more from the ring (x 2..=7, y 2..=3),
        // less the unknown one.
        let fs = FreeSpace::new(&m, 0.15);
        assert_eq!(fs.len(), 11);
        let mut rng = seeded(4);
        let p = fs.particles(5000, &mut rng);
        assert_eq!(p.len(), 5000);
        let mut hits = vec![0usize; m.cells.len()];
        for i in 0..p.len() {
            let c = m.geometry.cell_of(p.x[i], p.y[i]);
            assert!((2..=7).contains(&c.x) && (2..=3).contains(&c.y), "{c:?}");
            assert_ne!(c, Cell::new(2, 2));
            hits[m.geometry.index(c).unwrap()] += 1;
        }
        // Uniform: each of the 11 cells gets about 5000 / 11 = 455.
        assert!(
            hits.iter()
                .filter(|&&h| h > 0)
                .all(|&h| (350..560).contains(&h)),
            "{hits:?}"
        );
        let (s, c): (f64, f64) = (
            p.theta.iter().map(|t| t.sin()).sum(),
            p.theta.iter().map(|t| t.cos()).sum(),
        );
        assert!(
            s.abs() < 200.0 && c.abs() < 200.0,
            "headings not uniform: {s} {c}"
        );
        assert!((fs.area_m2() - 0.11).abs() < 1e-12);
    }

    #[test]
    fn same_seed_same_particles_and_an_all_wall_map_gives_none() {
        let fs = FreeSpace::new(&map(), 0.0);
        let draw = |seed| fs.particles(50, &mut seeded(seed));
        assert_eq!(draw(1), draw(1));
        assert_ne!(draw(1), draw(2));
        let mut walls = map();
        walls.cells.iter_mut().for_each(|c| *c = 100);
        let none = FreeSpace::new(&walls, 0.0);
        assert!(none.is_empty());
        assert!(none.particles(10, &mut seeded(1)).is_empty());
    }

    #[test]
    fn injection_replaces_about_p_and_a_reseed_appends() {
        let fs = FreeSpace::new(&map(), 0.15);
        let mut p = Particles::at_pose(4000, Pose2::new(9.0, 9.0, 0.0));
        let mut mask = Vec::new();
        let mut rng = seeded(5);
        let n = fs.inject(&mut p, 0.25, &mut rng, &mut mask);
        assert!((900..1100).contains(&n), "{n}");
        assert_eq!(mask.iter().filter(|&&m| m).count(), n);
        for i in 0..p.len() {
            assert_eq!(mask[i], p.x[i] != 9.0, "particle {i}");
        }
        fs.add_uniform(&mut p, 100, &mut rng, &mut mask);
        assert_eq!((p.len(), mask.len(), p.weight.len()), (4100, 4100, 4100));
        assert!(mask[4000..].iter().all(|&m| m) && p.x[4000..].iter().all(|&x| x < 0.5));
        assert!((p.weight.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    }
}

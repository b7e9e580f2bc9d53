//! The filter's confidence between scans, without ECS: augmented MCL's averages, the
//! state machine, the particles injected at the current scan, and the map's free space
//! and distances (cached per map version). The plugin calls it when weighing,
//! resampling and estimating; the equations are in `recovery.rs` and `quality.rs`.

use std::borrow::Cow;

use rand::Rng;

use super::free_space::FreeSpace;
use super::particles::Particles;
use super::quality::{FilterQuality, scan_fit, spread};
use super::recovery::{LikelihoodAverages, RecoveryConfig, StateMachine};
use crate::core::LocalizationState;
use crate::mapping::OccupancyGrid;
use crate::mapping::distance_grid::distance_transform;
use crate::sensor::scan_points::ScanPoints;

/// See the module doc.
#[derive(Clone, Debug, Default)]
pub struct Confidence {
    /// Augmented MCL's averages.
    pub averages: LikelihoodAverages,
    /// Searching, Tracking or Lost.
    pub machine: StateMachine,
    /// Particles injected at this scan's resampling (not weighed yet).
    pub injected: Vec<bool>,
    /// When the set was last seeded over the free space (None: due now).
    last_seed_s: Option<f64>,
    free_space: Option<(u64, FreeSpace)>,
    fit_distances: Option<(u64, Vec<f32>)>,
}

impl Confidence {
    /// Starting in `state`; a global start (Searching) counts as seeded at time 0.
    pub fn new(state: LocalizationState) -> Self {
        Self {
            machine: StateMachine::new(state),
            last_seed_s: (state == LocalizationState::Searching).then_some(0.0),
            ..Default::default()
        }
    }

    /// True while the filter has no pose it is confident of.
    pub fn searching(&self) -> bool {
        self.machine.state != LocalizationState::Tracking
    }

    /// True when a re-seed over the free space is due at `time_s` (while not Tracking).
    pub fn reseed_due(&self, time_s: f64, cfg: &RecoveryConfig) -> bool {
        self.searching()
            && self
                .last_seed_s
                .is_none_or(|t| time_s - t >= cfg.reseed_period_s - 1e-9)
    }

    /// Injects into the freshly resampled `p`: each particle with probability `p_inject`
    /// (augmented MCL), and `initial_particles` more when `reseed`. Returns how many.
    #[allow(clippy::too_many_arguments)]
    pub fn inject(
        &mut self,
        p: &mut Particles,
        p_inject: f64,
        reseed: bool,
        map: &OccupancyGrid,
        map_version: u64,
        time_s: f64,
        cfg: &RecoveryConfig,
        rng: &mut impl Rng,
    ) -> usize {
        if self
            .free_space
            .as_ref()
            .is_none_or(|(v, _)| *v != map_version)
        {
            self.free_space = Some((map_version, FreeSpace::new(map, cfg.clearance_m)));
        }
        let free = &self.free_space.as_ref().expect("built above").1;
        if p_inject > 0.0 {
            free.inject(p, p_inject, rng, &mut self.injected);
        }
        if reseed {
            free.add_uniform(p, cfg.initial_particles, rng, &mut self.injected);
            self.last_seed_s = Some(time_s);
        }
        self.injected.iter().filter(|&&b| b).count()
    }

    /// `p` without this scan's injected particles (weight 0: they are not weighed yet).
    pub fn weighed<'a>(&self, p: &'a Particles) -> Cow<'a, Particles> {
        if !self.injected.iter().any(|&b| b) {
            return Cow::Borrowed(p);
        }
        let mut w = p.clone();
        for (v, _) in w.weight.iter_mut().zip(&self.injected).filter(|(_, i)| **i) {
            *v = 0.0;
        }
        Cow::Owned(w)
    }

    /// The fit and spread of the weighed set `p` at its mean, into `q`; and, when
    /// `localizing`, the state machine's step (a change returned, and the averages
    /// restarted on convergence). `field` is the sensor model's distance grid for this
    /// map version when it has one.
    #[allow(clippy::too_many_arguments)]
    pub fn judge(
        &mut self,
        p: &Particles,
        points: &ScanPoints,
        map: &OccupancyGrid,
        map_version: u64,
        field: Option<&[f32]>,
        localizing: bool,
        cfg: &RecoveryConfig,
        q: &mut FilterQuality,
    ) -> Option<LocalizationState> {
        let pose = p.mean_pose();
        let d = match field {
            Some(d) => d,
            None => {
                if self
                    .fit_distances
                    .as_ref()
                    .is_none_or(|(v, _)| *v != map_version)
                {
                    let d = distance_transform(&map.geometry, |i| map.cells[i] > 0);
                    self.fit_distances = Some((map_version, d));
                }
                &self.fit_distances.as_ref().expect("built above").1
            }
        };
        q.fit = scan_fit(&map.geometry, d, &pose, points, cfg.fit_distance_m).unwrap_or(0.0);
        (q.spread_m, q.spread_rad) = spread(p);
        if !localizing {
            return None;
        }
        let before = self.machine.state;
        let a = &self.averages;
        let ratio = if a.w_slow > 0.0 {
            a.w_fast / a.w_slow
        } else {
            1.0
        };
        let after = self
            .machine
            .update(q.fit, q.spread_m, q.spread_rad, ratio, cfg);
        q.state = after;
        if before == after {
            return None;
        }
        match after {
            // A fresh start for the averages at the level of a good fit.
            LocalizationState::Tracking => self.averages.restart(q.log_likelihood_per_beam.exp()),
            LocalizationState::Lost => self.last_seed_s = None,
            LocalizationState::Searching => {}
        }
        Some(after)
    }
}

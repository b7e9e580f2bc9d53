//! The `lost` state, and recovery by augmented MCL.
//!
//! The quality figures it judges by are in `quality.rs`.
//!
//! **Augmented MCL** (Thrun, Burgard, Fox, *Probabilistic Robotics*, table 8.3): with
//! `0 < α_slow ≪ α_fast`, after each scan
//! `w_slow ← w_slow + α_slow (w_avg − w_slow)`, `w_fast ← w_fast + α_fast (w_avg − w_fast)`,
//! and at the next resampling each new particle is, with probability
//! `p = max(0, 1 − w_fast / w_slow)`, a pose drawn uniformly over the free space instead
//! of a copy. A sudden fall of the likelihood (kidnapping) makes `w_fast` drop below the
//! slowly moving `w_slow` and injects; steady tracking keeps `w_fast ≈ w_slow` and
//! injects none. Probabilities below `min_injection` inject nothing (a dead band, so
//! the ordinary swings of the likelihood do not scatter particles over the map). Both
//! averages start at the first scan's `w_avg`, and restart at the `w_avg` of the scan
//! that converges. Injection acts only while the filter is not Tracking (when lost, it
//! recovers): in tracking, the real drive-square log has three scans of a fast turn
//! that fit a random pose better than the true cloud (fit 0.5, p = 0.33), and
//! injecting there made the estimate jump 1.1 m.
//!
//! **Re-seeding**: random injection of at most N particles a scan almost never lands
//! near the truth when the likelihood of 300 beams is this sharp (a pose within 5 cm
//! and 3° is about 1e-5 of the Looper arena's pose space; measured, the filter settled
//! on a nearly symmetric wrong pose instead). So on becoming Lost, and every
//! `reseed_period_s` while Lost or Searching, the filter adds `initial_particles`
//! uniform poses to the set, as at a global start; the next resampling brings the count
//! back.
//!
//! **States**: `Searching` (global start: no estimate yet), `Tracking` and `Lost`.
//! Tracking becomes Lost after `lost_scans` scans in a row whose fit is below
//! `lost_fit`. The fit is the robust figure: a share, so 10 % of wild beams cost 10 %,
//! where the likelihood ratio falls as far for spurious ranges as for a pose 0.13 m
//! off, and lags the scans by its average (on the drive-square log it stays below 0.7
//! for five scans after a fast turn whose scans fit 0.46-0.51). With
//! `r = w_fast / w_slow`, Searching or Lost becomes Tracking after `converged_scans`
//! scans in a row whose spread is below `converged_spread_m` and
//! `converged_heading_rad`, whose fit is at least `converged_fit`, and with
//! `r ≥ converged_ratio`: the likelihood is back at its long-term level (a nearly
//! symmetric wrong pose of the hexagonal Looper arena fits 0.94 of the beams but has
//! r ≈ 0.9). The estimate is valid only while Tracking.

use serde::{Deserialize, Serialize};

use rand_distr::{Distribution, Normal};

use super::particles::Particles;
use crate::core::LocalizationState;
use crate::geometry::wrap_angle;

/// Global localization, lost detection and recovery (localization mode only: on a map
/// being built a poor fit means new ground, not a lost robot).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecoveryConfig {
    /// Particles drawn over the free space for a global start; the first resampling
    /// brings the count back to `particles` (or the KLD bound). Default 50000: about
    /// 2800 per m² of the 18 m² Dungeon arena, over all headings.
    pub initial_particles: usize,
    /// Free space keeps this far from occupied cell centres, m. Default 0.1 (about the
    /// MBot's radius).
    pub clearance_m: f64,
    /// A beam fits when its endpoint lies within this of an obstacle, m. Default 0.05
    /// (one cell, the likelihood field's σ). Measured at the truth: simulated scans fit
    /// 1.0, the real Sweep log 0.999 and the drive-square log 0.98 on average (0.46 at
    /// worst, in a fast turn); a pose 0.13 m off in the Looper arena fit 0.9.
    pub fit_distance_m: f64,
    /// Tracking becomes Lost below this fit. Default 0.5 (the Looper with 10 % spurious
    /// ranges and an unmapped box still fits 0.66 or more).
    pub lost_fit: f64,
    /// ... for this many scans in a row. Default 3.
    pub lost_scans: u32,
    /// Searching or Lost becomes Tracking at this fit or more. Default 0.9.
    pub converged_fit: f64,
    /// ... with the position spread below this, m. Default 0.05.
    pub converged_spread_m: f64,
    /// ... and the heading spread below this, rad. Default 0.1.
    pub converged_heading_rad: f64,
    /// ... and `w_fast / w_slow` at least this. Default 0.95.
    pub converged_ratio: f64,
    /// ... for this many scans in a row. Default 5 (a cloud collapsed on a few samples
    /// of the global start is tight at once but still a few cm off; 0.5 s of roughening
    /// refines it).
    pub converged_scans: u32,
    /// Augmented MCL's slow average rate. Default 0.005 (a 20 s memory at 10 Hz).
    pub alpha_slow: f64,
    /// Augmented MCL's fast average rate. Default 0.2 (0.5 s).
    pub alpha_fast: f64,
    /// While Lost or Searching, `initial_particles` uniform poses are added this often,
    /// s (and on becoming Lost). Default 3.
    pub reseed_period_s: f64,
    /// Inject random particles (augmented MCL). Default true.
    pub inject: bool,
    /// Injection probabilities below this inject nothing. Default 0.3: the per-beam
    /// likelihood moves by up to ±20 % as the view changes, and spurious ranges or an
    /// unmapped box lower it by as much (measured on the faults Looper: p at most
    /// 0.25), while a kidnapping drives p past 0.3 within 0.2 s.
    pub min_injection: f64,
    /// Position jitter added after resampling while not Tracking, m (roughening, so a
    /// cloud that collapsed on a few samples still refines). Default 0.01.
    pub search_jitter_xy_m: f64,
    /// Heading jitter while not Tracking, rad. Default 0.01.
    pub search_jitter_theta_rad: f64,
}

impl Default for RecoveryConfig {
    fn default() -> Self {
        Self {
            initial_particles: 50_000,
            clearance_m: 0.1,
            fit_distance_m: 0.05,
            lost_fit: 0.5,
            lost_scans: 3,
            converged_fit: 0.9,
            converged_spread_m: 0.05,
            converged_heading_rad: 0.1,
            converged_ratio: 0.95,
            converged_scans: 5,
            reseed_period_s: 3.0,
            alpha_slow: 0.005,
            alpha_fast: 0.2,
            inject: true,
            min_injection: 0.3,
            search_jitter_xy_m: 0.01,
            search_jitter_theta_rad: 0.01,
        }
    }
}

impl RecoveryConfig {
    /// Checks the values; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        if self.initial_particles == 0 {
            return Err("initial_particles must be > 0".into());
        }
        crate::core::config_file::require_positive(&[
            ("fit_distance_m", self.fit_distance_m),
            ("converged_spread_m", self.converged_spread_m),
            ("converged_heading_rad", self.converged_heading_rad),
            ("alpha_slow", self.alpha_slow),
            ("alpha_fast", self.alpha_fast),
            ("reseed_period_s", self.reseed_period_s),
            ("converged_ratio", self.converged_ratio),
        ])?;
        crate::core::config_file::require_non_negative(&[
            ("clearance_m", self.clearance_m),
            ("search_jitter_xy_m", self.search_jitter_xy_m),
            ("search_jitter_theta_rad", self.search_jitter_theta_rad),
        ])?;
        for (name, v) in [
            ("lost_fit", self.lost_fit),
            ("converged_fit", self.converged_fit),
            ("min_injection", self.min_injection),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(format!("{name} must be in [0, 1] (got {v})"));
            }
        }
        if !(self.alpha_slow < self.alpha_fast && self.alpha_fast <= 1.0) {
            return Err("alpha_slow < alpha_fast <= 1 is required".into());
        }
        if self.lost_fit > self.converged_fit {
            return Err("lost_fit must not exceed converged_fit".into());
        }
        if self.lost_scans == 0 || self.converged_scans == 0 {
            return Err("lost_scans and converged_scans must be >= 1".into());
        }
        Ok(())
    }
}

/// Augmented MCL's short- and long-term averages of the per-beam likelihood.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LikelihoodAverages {
    /// Long-term average.
    pub w_slow: f64,
    /// Short-term average.
    pub w_fast: f64,
    started: bool,
}

impl LikelihoodAverages {
    /// Takes one scan's `w_avg`.
    pub fn update(&mut self, w_avg: f64, cfg: &RecoveryConfig) {
        if !w_avg.is_finite() {
            return;
        }
        if !self.started {
            self.restart(w_avg);
            return;
        }
        self.w_slow += cfg.alpha_slow * (w_avg - self.w_slow);
        self.w_fast += cfg.alpha_fast * (w_avg - self.w_fast);
    }

    /// Both averages set to `w_avg`.
    pub fn restart(&mut self, w_avg: f64) {
        self.w_slow = w_avg;
        self.w_fast = w_avg;
        self.started = true;
    }

    /// `max(0, 1 − w_fast / w_slow)`, or 0 under `min_injection`.
    pub fn injection_probability(&self, cfg: &RecoveryConfig) -> f64 {
        if !(self.w_slow > 0.0) {
            return 0.0;
        }
        let p = (1.0 - self.w_fast / self.w_slow).max(0.0);
        if p < cfg.min_injection { 0.0 } else { p }
    }
}

/// Roughening (Gordon et al. 1993): adds `N(0, σ_xy)` to each position coordinate and
/// `N(0, σ_θ)` to each heading, skipping the particles marked in `skip`, so that copies
/// of one sample spread again and a collapsed cloud can still refine.
pub fn roughen(
    p: &mut Particles,
    xy_std_m: f64,
    theta_std_rad: f64,
    skip: &[bool],
    rng: &mut impl rand::Rng,
) {
    let (Ok(nxy), Ok(nth)) = (Normal::new(0.0, xy_std_m), Normal::new(0.0, theta_std_rad)) else {
        return;
    };
    for i in (0..p.len()).filter(|&i| !skip.get(i).copied().unwrap_or(false)) {
        p.x[i] += nxy.sample(rng);
        p.y[i] += nxy.sample(rng);
        p.theta[i] = wrap_angle(p.theta[i] + nth.sample(rng));
    }
}

/// The state machine of the module doc: counts of good and bad scans in a row.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StateMachine {
    /// The state.
    pub state: LocalizationState,
    good: u32,
    bad: u32,
}

impl StateMachine {
    /// Starting in `state`.
    pub fn new(state: LocalizationState) -> Self {
        Self {
            state,
            good: 0,
            bad: 0,
        }
    }

    /// Takes one scan's fit, spread and `r = w_fast / w_slow`; returns the new state.
    pub fn update(
        &mut self,
        fit: f64,
        spread_m: f64,
        spread_rad: f64,
        ratio: f64,
        cfg: &RecoveryConfig,
    ) -> LocalizationState {
        use LocalizationState::*;
        match self.state {
            Tracking => {
                self.bad = if fit < cfg.lost_fit { self.bad + 1 } else { 0 };
                if self.bad >= cfg.lost_scans {
                    self.state = Lost;
                    self.bad = 0;
                    self.good = 0;
                }
            }
            Searching | Lost => {
                let converged = ratio >= cfg.converged_ratio
                    && fit >= cfg.converged_fit
                    && spread_m <= cfg.converged_spread_m
                    && spread_rad <= cfg.converged_heading_rad;
                self.good = if converged { self.good + 1 } else { 0 };
                if self.good >= cfg.converged_scans {
                    self.state = Tracking;
                    self.good = 0;
                    self.bad = 0;
                }
            }
        }
        self.state
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn averages_follow_thrun_and_inject_only_on_a_fall() {
        let cfg = RecoveryConfig::default();
        let mut a = LikelihoodAverages::default();
        let cfg = RecoveryConfig {
            min_injection: 0.0,
            ..cfg
        };
        for _ in 0..100 {
            a.update(0.8, &cfg);
        }
        assert_eq!(a.injection_probability(&cfg), 0.0);
        // A kidnap: the per-beam likelihood falls to 0.2.
        a.update(0.2, &cfg);
        // w_fast = 0.8 + 0.2 (0.2 - 0.8) = 0.68, w_slow = 0.8 - 0.003 = 0.797.
        assert!((a.w_fast - 0.68).abs() < 1e-12 && (a.w_slow - 0.797).abs() < 1e-12);
        let p = a.injection_probability(&cfg);
        assert!((p - (1.0 - 0.68 / 0.797)).abs() < 1e-12, "{p}");
        for _ in 0..10 {
            a.update(0.2, &cfg);
        }
        assert!(a.injection_probability(&cfg) > 0.6);
        // A rise never injects.
        a.restart(0.2);
        a.update(0.9, &cfg);
        assert_eq!(a.injection_probability(&cfg), 0.0);
    }

    #[test]
    fn states_need_runs_of_scans() {
        use LocalizationState::*;
        let cfg = RecoveryConfig::default();
        // (fit, spread m, ratio) of each scan and the state after it.
        let good = (0.95, 0.02, 1.0);
        let mut scans = vec![
            (good, Searching),
            (good, Searching),
            ((0.95, 0.5, 1.0), Searching),
        ];
        // The spread scan broke the run: `converged_scans` good ones are needed again.
        for k in 1..=cfg.converged_scans {
            scans.push((
                good,
                if k == cfg.converged_scans {
                    Tracking
                } else {
                    Searching
                },
            ));
        }
        // `lost_scans` bad fits in a row lose it; a good fit alone does not bring it back.
        for k in 1..=cfg.lost_scans {
            scans.push((
                (0.1, 0.02, 1.0),
                if k == cfg.lost_scans { Lost } else { Tracking },
            ));
        }
        scans.push((good, Lost));
        let mut s = StateMachine::new(Searching);
        for (i, ((fit, m, r), want)) in scans.into_iter().enumerate() {
            assert_eq!(s.update(fit, m, 0.02, r, &cfg), want, "scan {i}");
        }
        // A low ratio alone does not lose a well fitting filter; r = 0.9 never converges.
        let mut t = StateMachine::new(Tracking);
        for _ in 0..10 {
            t.update(1.0, 0.01, 0.01, 0.6, &cfg);
        }
        assert_eq!(t.state, Tracking);
        for _ in 0..cfg.lost_scans {
            t.update(0.2, 0.01, 0.01, 0.6, &cfg);
        }
        assert_eq!(t.state, Lost);
        for _ in 0..10 {
            t.update(1.0, 0.01, 0.01, 0.9, &cfg);
        }
        assert_eq!(t.state, Lost);
    }

    #[test]
    fn roughening_spreads_copies_and_skips_the_marked() {
        let mut p = Particles::at_pose(2000, crate::geometry::Pose2::new(1.0, 2.0, 3.1));
        let mut skip = vec![false; 2000];
        skip[7] = true;
        let mut rng = crate::core::rng::stream(1, 2, 3, 4);
        roughen(&mut p, 0.01, 0.02, &skip, &mut rng);
        assert_eq!((p.x[7], p.y[7], p.theta[7]), (1.0, 2.0, 3.1));
        let (sm, sr) = crate::localization::quality::spread(&p);
        // sqrt(2) x 0.01 in position; the heading wraps across pi and stays in range.
        assert!(
            (sm - 0.0141).abs() < 0.001 && (sr - 0.02).abs() < 0.002,
            "{sm} {sr}"
        );
        assert!(p.theta.iter().all(|t| t.abs() <= std::f64::consts::PI));
    }
}

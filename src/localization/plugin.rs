//! Adapts the particle filter to the tick: `Predict` (odometry, scan preparation,
//! action model), `Weigh` (sensor model), `Resample`, `Estimate`.
//!
//! Only the newest scan of a tick is processed (a source delivering faster than 10 Hz
//! has the older ones counted in `CurrentScan::skipped_total`).
//!
//! In localization mode the filter also keeps its confidence (`recovery.rs`): it may
//! start `Searching` from particles spread over the map's free space, becomes
//! `Tracking` once converged, `Lost` when the scans stop fitting, and injects random
//! particles at resampling by augmented MCL. Particles injected this tick are left out
//! of this tick's estimate (they have not been weighed yet). With KLD sampling on, each
//! resampling chooses the particle count (`kld.rs`).

use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;

use rand::RngExt;
use rand_distr::{Distribution, Normal};
use serde::Serialize;

use super::free_space::FreeSpace;
use super::motion_model::predict;
use super::particles::Particles;
use super::recovery::{
    LikelihoodAverages, StateMachine, log_per_beam_likelihood, scan_fit, spread,
};
use super::resample::{low_variance_indices, resample_to};
use super::rng::stream;
use super::scan_points::ScanPoints;
use super::sensor_model::{SensorModel, apply_log_likelihoods, log_likelihoods};
use crate::app::{
    CurrentScan, LocalizationState, Mode, PoseEstimate, RunSeed, SensorInbox, StackSetup, TickClock,
};
use crate::config::StackConfig;
use crate::geometry::{Pose2, StampedPose, interpolate_track, wrap_angle};
use crate::mapping::distance_grid::distance_transform;
use crate::mapping::plugin::OccupancyMap;
use crate::schedule::RobotSystems;

/// Random stream purposes (with 0 the initial set, 1 the action model, 2 resampling).
const PURPOSE_INJECT: u64 = 3;
const PURPOSE_JITTER: u64 = 4;
const PURPOSE_KLD: u64 = 5;

/// The filter's figures at one weighed scan (a row of `localization.csv`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct FilterQuality {
    /// Time of the scan, s.
    pub time_s: f64,
    /// State after this scan.
    pub state: LocalizationState,
    /// Particles after resampling.
    pub particles: usize,
    /// Effective sample size after weighing.
    pub neff: f64,
    /// Share of hit beams within `fit_distance_m` of an obstacle at the estimate.
    pub fit: f64,
    /// Weighted position spread, m.
    pub spread_m: f64,
    /// Circular heading spread, rad.
    pub spread_rad: f64,
    /// `ln w_avg`, the per-beam log predictive likelihood.
    pub log_likelihood_per_beam: f64,
    /// Augmented MCL's long-term average.
    pub w_slow: f64,
    /// Augmented MCL's short-term average.
    pub w_fast: f64,
    /// Injection probability used at this scan's resampling.
    pub injection_probability: f64,
    /// Particles injected at this scan's resampling.
    pub injected: usize,
    /// True when the set was resampled.
    pub resampled: bool,
}

/// The filter's confidence: the latest figures and the run's totals.
#[derive(Resource, Clone, Debug, Default)]
pub struct FilterHealth {
    /// Figures of the latest weighed scan.
    pub latest: FilterQuality,
    /// True when `latest` is from this tick.
    pub fresh: bool,
    /// Times the filter became Tracking from Searching or Lost, s.
    pub converged_at_s: Vec<f64>,
    /// Times the filter became Lost, s.
    pub lost_at_s: Vec<f64>,
    /// Particles injected so far.
    pub injected_total: u64,
}

/// The particle set.
#[derive(Resource, Clone, Debug, Default)]
pub struct ParticleSet(pub Particles);

/// Filter state between ticks: recent odometry and known poses, the odometry pose at
/// the last processed scan, the sensor model built for the current map version, and
/// scratch buffers.
#[derive(Resource, Default)]
pub struct FilterState {
    /// Recent odometry, time-sorted (the last few seconds).
    pub odometry: Vec<StampedPose>,
    /// Recent known poses (mapping mode), time-sorted.
    pub known: Vec<StampedPose>,
    /// Odometry at the previous scan's reference time.
    pub last_odometry: Option<Pose2>,
    /// Odometry at the current scan's reference time.
    pub scan_odometry: Option<Pose2>,
    model: Option<(u64, SensorModel)>,
    log_l: Vec<f64>,
    indices: Vec<usize>,
    scratch: Particles,
    /// Scans weighed so far.
    pub scans_weighed: u64,
    /// Resampling passes so far.
    pub resamples: u64,
    /// Free space of the map (version) for injection.
    free_space: Option<(u64, FreeSpace)>,
    /// Distance to the nearest occupied cell, per cell, for the fit (map version).
    fit_distances: Option<(u64, Vec<f32>)>,
    averages: LikelihoodAverages,
    machine: StateMachine,
    /// Particles injected at this tick's resampling (excluded from its estimate).
    injected: Vec<bool>,
    /// When the set was last re-seeded over the free space (None: due now).
    last_seed_s: Option<f64>,
}

/// How long odometry and known poses are kept, seconds.
const HISTORY_S: f64 = 60.0;

fn append_history(track: &mut Vec<StampedPose>, new: impl IntoIterator<Item = StampedPose>) {
    for p in new {
        // Keep the track sorted; drop samples that do not move time forward.
        if track.last().is_none_or(|l| p.t > l.t) {
            track.push(p);
        }
    }
    if let Some(last) = track.last().map(|l| l.t) {
        let keep_from = track.partition_point(|p| p.t < last - HISTORY_S);
        if keep_from > 0 {
            track.drain(..keep_from.min(track.len() - 1));
        }
    }
}

/// The pose of a track at `t`, clamped to its ends.
fn pose_at(track: &[StampedPose], t: f64) -> Option<Pose2> {
    let (first, last) = (track.first()?, track.last()?);
    if t <= first.t {
        return Some(first.pose);
    }
    if t >= last.t {
        return Some(last.pose);
    }
    interpolate_track(track, t)
}

/// Takes in odometry, prepares the newest scan, and moves the particles by the
/// odometry since the previous scan.
fn predict_particles(
    inbox: Res<SensorInbox>,
    clock: Res<TickClock>,
    seed: Res<RunSeed>,
    config: Res<StackConfig>,
    mut state: ResMut<FilterState>,
    mut current: ResMut<CurrentScan>,
    mut particles: ResMut<ParticleSet>,
) {
    let state = &mut *state;
    append_history(
        &mut state.odometry,
        inbox.odometry.iter().map(|o| StampedPose {
            t: o.time_s,
            pose: o.pose,
        }),
    );
    append_history(&mut state.known, inbox.known_poses.iter().copied());
    current.points = None;
    let Some(scan) = inbox.scans.last() else {
        return;
    };
    current.skipped_total += inbox.scans.len() as u64 - 1;
    let last_dt = scan.beams.iter().map(|b| b.dt_s as f64).fold(0.0, f64::max);
    let t_ref = scan.time_s + last_dt;
    let odom_ref = pose_at(&state.odometry, t_ref);
    let insert = &config.map.insert;
    let deskew = config.filter.deskew;
    let odometry = &state.odometry;
    let points = ScanPoints::new(
        scan,
        insert.min_range_m,
        insert.max_range_m,
        1,
        |dt| match (odom_ref, deskew) {
            (Some(r), true) => r.relative(&pose_at(odometry, scan.time_s + dt).unwrap_or(r)),
            _ => Pose2::default(),
        },
    );
    current.points = Some(points);
    current.time_s = t_ref;
    state.scan_odometry = odom_ref;
    if config.mode != Mode::Mapping
        && let (Some(from), Some(to)) = (state.last_odometry, odom_ref)
    {
        predict(
            &mut particles.0,
            &from,
            &to,
            &config.filter.action_model,
            seed.0,
            clock.tick,
        );
    }
    if odom_ref.is_some() {
        state.last_odometry = odom_ref;
    }
}

/// Weighs the particles by the current scan against the map.
fn weigh_particles(
    current: Res<CurrentScan>,
    config: Res<StackConfig>,
    map: Res<OccupancyMap>,
    mut state: ResMut<FilterState>,
    mut particles: ResMut<ParticleSet>,
    mut health: ResMut<FilterHealth>,
) {
    health.fresh = false;
    let Some(points) = &current.points else {
        return;
    };
    if config.mode == Mode::Mapping {
        return;
    }
    let state = &mut *state;
    if state.model.as_ref().is_none_or(|(v, _)| *v != map.version) {
        state.model = Some((
            map.version,
            SensorModel::build(&config.filter.sensor_model, &map.grid),
        ));
    }
    let model = &state.model.as_ref().expect("built above").1;
    log_likelihoods(model, &particles.0, points, &mut state.log_l);
    let beams = points.hit.iter().filter(|&&h| h).count();
    let ln_w = log_per_beam_likelihood(&particles.0.weight, &state.log_l, beams);
    apply_log_likelihoods(&mut particles.0, &state.log_l);
    state.scans_weighed += 1;
    let q = &mut health.latest;
    *q = FilterQuality {
        time_s: current.time_s,
        neff: particles.0.effective_sample_size(),
        log_likelihood_per_beam: ln_w.unwrap_or(f64::NEG_INFINITY),
        ..Default::default()
    };
    if let Some(l) = ln_w {
        state.averages.update(l.exp(), &config.filter.recovery);
    }
    q.w_slow = state.averages.w_slow;
    q.w_fast = state.averages.w_fast;
}

/// Resamples when the policy asks for it, when augmented MCL injects, or when the
/// particle count must change (after a global start, or by KLD sampling).
fn resample_particles(
    current: Res<CurrentScan>,
    config: Res<StackConfig>,
    clock: Res<TickClock>,
    seed: Res<RunSeed>,
    map: Res<OccupancyMap>,
    mut state: ResMut<FilterState>,
    mut particles: ResMut<ParticleSet>,
    mut health: ResMut<FilterHealth>,
) {
    let state = &mut *state;
    state.injected.clear();
    if current.points.is_none() || config.mode == Mode::Mapping {
        return;
    }
    let f = &config.filter;
    let rec = &f.recovery;
    let localizing = config.mode == Mode::Localization;
    let p_inject = if localizing && rec.inject {
        state.averages.injection_probability(rec)
    } else {
        0.0
    };
    let p = &mut particles.0;
    let target = if f.kld.enabled {
        // The bins a resample at the largest count would fill (module doc of kld.rs).
        let mut probe = stream(seed.0, clock.tick, PURPOSE_KLD, 0);
        low_variance_indices(
            &p.weight,
            f.kld.max_particles,
            &mut probe,
            &mut state.indices,
        );
        f.kld.bound(f.kld.filled_bins(p, &state.indices))
    } else {
        f.particles
    };
    health.latest.injection_probability = p_inject;
    let searching = localizing && state.machine.state != LocalizationState::Tracking;
    let reseed = searching
        && state
            .last_seed_s
            .is_none_or(|t| current.time_s - t >= rec.reseed_period_s - 1e-9);
    if !(f.resample.should_resample(p) || p_inject > 0.0 || reseed || target != p.len()) {
        health.latest.particles = p.len();
        return;
    }
    let mut rng = stream(seed.0, clock.tick, 2, 0);
    resample_to(p, target, &mut rng, &mut state.indices, &mut state.scratch);
    state.resamples += 1;
    health.latest.resampled = true;
    health.latest.particles = p.len();
    if p_inject > 0.0 || reseed {
        if state
            .free_space
            .as_ref()
            .is_none_or(|(v, _)| *v != map.version)
        {
            state.free_space = Some((map.version, FreeSpace::new(&map.grid, rec.clearance_m)));
        }
        let free = &state.free_space.as_ref().expect("built above").1;
        let mut rng = stream(seed.0, clock.tick, PURPOSE_INJECT, 0);
        state.injected.resize(p.len(), false);
        if p_inject > 0.0 {
            for i in 0..p.len() {
                if rng.random::<f64>() < p_inject
                    && let Some(pose) = free.sample(&mut rng)
                {
                    (p.x[i], p.y[i], p.theta[i]) = (pose.x, pose.y, pose.theta);
                    state.injected[i] = true;
                }
            }
        }
        if reseed {
            let extra = free.particles(rec.initial_particles, &mut rng);
            p.x.extend_from_slice(&extra.x);
            p.y.extend_from_slice(&extra.y);
            p.theta.extend_from_slice(&extra.theta);
            p.weight.resize(p.x.len(), 0.0);
            p.reset_weights();
            state.injected.resize(p.len(), true);
            state.last_seed_s = Some(current.time_s);
        }
        let n = state.injected.iter().filter(|&&b| b).count();
        health.latest.injected = n;
        health.injected_total += n as u64;
    }
    if localizing
        && state.machine.state != LocalizationState::Tracking
        && (rec.search_jitter_xy_m > 0.0 || rec.search_jitter_theta_rad > 0.0)
    {
        // Roughening: copies of one sample spread again, so the cloud can still refine.
        let nxy = Normal::new(0.0, rec.search_jitter_xy_m).expect("validated std");
        let nth = Normal::new(0.0, rec.search_jitter_theta_rad).expect("validated std");
        let mut rng = stream(seed.0, clock.tick, PURPOSE_JITTER, 0);
        for i in 0..p.len() {
            if state.injected.get(i).copied().unwrap_or(false) {
                continue;
            }
            p.x[i] += nxy.sample(&mut rng);
            p.y[i] += nxy.sample(&mut rng);
            p.theta[i] = wrap_angle(p.theta[i] + nth.sample(&mut rng));
        }
    }
}

/// Writes the pose estimate: the particles' mean (or the known pose in mapping mode),
/// and that estimate carried to the current tick by odometry.
fn estimate_pose(
    current: Res<CurrentScan>,
    config: Res<StackConfig>,
    map: Res<OccupancyMap>,
    mut state: ResMut<FilterState>,
    mut health: ResMut<FilterHealth>,
    particles: Res<ParticleSet>,
    mut estimate: ResMut<PoseEstimate>,
) {
    estimate.fresh = false;
    if let Some(points) = &current.points {
        let pose = match config.mode {
            Mode::Mapping => pose_at(&state.known, current.time_s),
            _ => {
                let p = &particles.0;
                if state.injected.iter().any(|&b| b) {
                    // This tick's injected particles have not been weighed yet.
                    let mut weighed = p.clone();
                    for (w, _) in weighed
                        .weight
                        .iter_mut()
                        .zip(&state.injected)
                        .filter(|(_, i)| **i)
                    {
                        *w = 0.0;
                    }
                    judge(&mut state, &mut health, &config, &map, &weighed, points)
                } else {
                    judge(&mut state, &mut health, &config, &map, p, points)
                }
            }
        };
        if let Some(pose) = pose {
            estimate.pose = pose;
            estimate.time_s = current.time_s;
            estimate.fresh = true;
            estimate.valid = config.mode != Mode::Localization
                || state.machine.state == LocalizationState::Tracking;
            estimate.state = if config.mode == Mode::Localization {
                state.machine.state
            } else {
                LocalizationState::Tracking
            };
        }
    }
    // Carry forward with the odometry since the scan.
    estimate.pose_now = match (state.scan_odometry, state.odometry.last()) {
        (Some(at_scan), Some(now)) if estimate.valid => {
            estimate.pose.compose(&at_scan.relative(&now.pose))
        }
        _ => estimate.pose,
    };
}

/// The estimate of a weighed set (its mean), with the quality figures at it, and the
/// state machine's step (localization mode only).
fn judge(
    state: &mut FilterState,
    health: &mut FilterHealth,
    config: &StackConfig,
    map: &OccupancyMap,
    p: &Particles,
    points: &ScanPoints,
) -> Option<Pose2> {
    let pose = p.mean_pose();
    let rec = &config.filter.recovery;
    if state
        .fit_distances
        .as_ref()
        .is_none_or(|(v, _)| *v != map.version)
    {
        let g = &map.grid;
        state.fit_distances = Some((
            map.version,
            distance_transform(&g.geometry, |i| g.cells[i] > 0),
        ));
    }
    let d = &state.fit_distances.as_ref().expect("built above").1;
    let fit = scan_fit(&map.grid.geometry, d, &pose, points, rec.fit_distance_m).unwrap_or(0.0);
    let (spread_m, spread_rad) = spread(p);
    let q = &mut health.latest;
    (q.fit, q.spread_m, q.spread_rad) = (fit, spread_m, spread_rad);
    if config.mode == Mode::Localization {
        let before = state.machine.state;
        let a = &state.averages;
        let ratio = if a.w_slow > 0.0 {
            a.w_fast / a.w_slow
        } else {
            1.0
        };
        let after = state.machine.update(fit, spread_m, spread_rad, ratio, rec);
        if before != after {
            match after {
                LocalizationState::Tracking => {
                    health.converged_at_s.push(q.time_s);
                    // A fresh start for the averages at the level of a good fit.
                    state.averages.restart(q.log_likelihood_per_beam.exp());
                }
                LocalizationState::Lost => {
                    health.lost_at_s.push(q.time_s);
                    state.last_seed_s = None;
                }
                LocalizationState::Searching => {}
            }
        }
        q.state = after;
    }
    health.fresh = true;
    Some(pose)
}

/// The particle filter plugin.
pub struct LocalizationPlugin {
    particles: Particles,
    start: Pose2,
    state: LocalizationState,
}

impl LocalizationPlugin {
    /// The filter for `setup`: particles around the start pose.
    pub fn new(setup: &StackSetup) -> Self {
        let f = &setup.config.filter;
        let n = if setup.config.mode == Mode::Mapping {
            0
        } else {
            f.particles
        };
        let global = match (&setup.prior_map, setup.config.mode, setup.start_known) {
            (Some(map), Mode::Localization, false) => Some(map),
            _ => None,
        };
        if let Some(map) = global {
            let free = FreeSpace::new(map, f.recovery.clearance_m);
            let mut rng = stream(setup.seed, 0, PURPOSE_INJECT, 0);
            return Self {
                particles: free.particles(f.recovery.initial_particles, &mut rng),
                start: setup.start,
                state: LocalizationState::Searching,
            };
        }
        let mut rng = stream(setup.seed, 0, 0, 0);
        let particles = Particles::around_pose(
            n,
            setup.start,
            f.initial_xy_std_m,
            f.initial_theta_std_rad,
            &mut rng,
        );
        Self {
            particles,
            start: setup.start,
            state: LocalizationState::Tracking,
        }
    }
}

impl Plugin for LocalizationPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(ParticleSet(self.particles.clone()))
            .insert_resource(FilterState {
                machine: StateMachine::new(self.state),
                last_seed_s: (self.state == LocalizationState::Searching).then_some(0.0),
                ..Default::default()
            })
            .insert_resource(FilterHealth::default())
            .insert_resource(PoseEstimate {
                pose: self.start,
                pose_now: self.start,
                valid: self.state == LocalizationState::Tracking,
                state: self.state,
                ..Default::default()
            })
            .add_systems(
                crate::schedule::Tick,
                (
                    predict_particles.in_set(RobotSystems::Predict),
                    weigh_particles.in_set(RobotSystems::Weigh),
                    resample_particles.in_set(RobotSystems::Resample),
                    estimate_pose.in_set(RobotSystems::Estimate),
                ),
            );
    }
}

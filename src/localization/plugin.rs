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

use super::confidence::Confidence;
use super::free_space::FreeSpace;
use super::motion_model::predict;
use super::particles::Particles;
pub use super::quality::FilterQuality;
use super::quality::log_per_beam_likelihood;
use super::recovery::roughen;
use super::resample::{low_variance_indices, resample_to};
use super::rng::stream;
use super::scan_points::ScanPoints;
use super::sensor_model::{SensorModel, apply_log_likelihoods, log_likelihoods};
use crate::app::{
    CurrentScan, LocalizationState, Mode, PoseEstimate, RunSeed, SensorInbox, StackSetup, TickClock,
};
use crate::config::StackConfig;
use crate::geometry::{Pose2, StampedPose, interpolate_track};
use crate::mapping::plugin::OccupancyMap;
use crate::schedule::RobotSystems;

/// Random stream purposes (with 0 the initial set, 1 the action model, 2 resampling).
const PURPOSE_INJECT: u64 = 3;
const PURPOSE_JITTER: u64 = 4;
const PURPOSE_KLD: u64 = 5;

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
    /// Confidence, lost state and recovery.
    confidence: Confidence,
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
    let q = &mut health.latest;
    *q = FilterQuality {
        time_s: current.time_s,
        neff: particles.0.effective_sample_size(),
        log_likelihood_per_beam: ln_w.unwrap_or(f64::NEG_INFINITY),
        ..Default::default()
    };
    if let Some(l) = ln_w {
        state
            .confidence
            .averages
            .update(l.exp(), &config.filter.recovery);
    }
    q.w_slow = state.confidence.averages.w_slow;
    q.w_fast = state.confidence.averages.w_fast;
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
    let conf = &mut state.confidence;
    conf.injected.clear();
    if current.points.is_none() || config.mode == Mode::Mapping {
        return;
    }
    let f = &config.filter;
    let rec = &f.recovery;
    let localizing = config.mode == Mode::Localization;
    // Injection only while not Tracking: see the module doc of recovery.rs.
    let p_inject = if localizing && rec.inject && conf.searching() {
        conf.averages.injection_probability(rec)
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
    let q = &mut health.latest;
    q.injection_probability = p_inject;
    let reseed = localizing && conf.reseed_due(current.time_s, rec);
    if !(f.resample.should_resample(p) || p_inject > 0.0 || reseed || target != p.len()) {
        q.particles = p.len();
        return;
    }
    let mut rng = stream(seed.0, clock.tick, 2, 0);
    resample_to(p, target, &mut rng, &mut state.indices, &mut state.scratch);
    (q.resampled, q.particles) = (true, p.len());
    if p_inject > 0.0 || reseed {
        let mut rng = stream(seed.0, clock.tick, PURPOSE_INJECT, 0);
        let t = current.time_s;
        q.injected = conf.inject(
            p,
            p_inject,
            reseed,
            &map.grid,
            map.version,
            t,
            rec,
            &mut rng,
        );
        health.injected_total += q.injected as u64;
    }
    if localizing && conf.searching() {
        let mut rng = stream(seed.0, clock.tick, PURPOSE_JITTER, 0);
        let (xy, th) = (rec.search_jitter_xy_m, rec.search_jitter_theta_rad);
        roughen(p, xy, th, &conf.injected, &mut rng);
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
                let state = &mut *state;
                let weighed = state.confidence.weighed(&particles.0);
                // The likelihood field's distances serve for the fit (same map version,
                // cut at 0.5 m, far beyond the fit distance); the report's has none.
                let field = match &state.model {
                    Some((v, SensorModel::LikelihoodField { distance_m, .. }))
                        if *v == map.version =>
                    {
                        Some(distance_m.as_slice())
                    }
                    _ => None,
                };
                let localizing = config.mode == Mode::Localization;
                let rec = &config.filter.recovery;
                let health = &mut *health;
                let q = &mut health.latest;
                let change = state.confidence.judge(
                    &weighed,
                    points,
                    &map.grid,
                    map.version,
                    field,
                    localizing,
                    rec,
                    q,
                );
                match change {
                    Some(LocalizationState::Tracking) => health.converged_at_s.push(q.time_s),
                    Some(LocalizationState::Lost) => health.lost_at_s.push(q.time_s),
                    _ => {}
                }
                health.fresh = true;
                Some(weighed.mean_pose())
            }
        };
        if let Some(pose) = pose {
            estimate.pose = pose;
            estimate.time_s = current.time_s;
            estimate.fresh = true;
            estimate.valid = config.mode != Mode::Localization || !state.confidence.searching();
            estimate.state = if config.mode == Mode::Localization {
                state.confidence.machine.state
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
                confidence: Confidence::new(self.state),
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

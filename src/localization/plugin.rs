//! Adapts the particle filter to the tick: `Predict` (action model), `Weigh` (sensor
//! model), `Resample` (low variance, with augmented MCL's injection), `Confidence` (the
//! lost / recovery state machine) and `Estimate` (the weighed mean). It reads the scan
//! prepared in `Prepare` and the map; it is not part of mapping mode.
//!
//! In localization mode the filter also keeps its confidence (`recovery.rs`): it may
//! start `Searching` from particles spread over the map's free space, becomes
//! `Tracking` once converged, `Lost` when the scans stop fitting, and injects random
//! particles at resampling by augmented MCL. Particles injected this tick are left out
//! of this tick's estimate (they have not been weighed yet). With KLD sampling on, each
//! resampling chooses the particle count (`kld.rs`). With `refine` on, the estimate is
//! then matched to the map (`refine.rs`, `scan_match.rs`).

use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;

use super::confidence::Confidence;
use super::config::FilterConfig;
use super::field_update::update_flags;
use super::free_space::FreeSpace;
use super::motion_model::predict;
use super::particles::Particles;
pub use super::quality::FilterQuality;
use super::quality::log_per_beam_likelihood;
use super::recovery::roughen;
use super::resample::{low_variance_indices, resample_to};
use super::scan_match::DistanceField;
use super::sensor_model::{SensorModel, apply_log_likelihoods, log_likelihoods_with};
use crate::core::rng::stream;
use crate::core::schedule::{RobotSystems, Tick};
use crate::core::{LocalizationState, Mode, PoseEstimate, PreparedScan, RunSeed, TickClock};
use crate::geometry::Pose2;
use crate::mapping::OccupancyGrid;
use crate::mapping::plugin::OccupancyMap;

/// Random stream purposes (1 is the action model's, in `motion_model.rs`).
const PURPOSE_INITIAL: u64 = 0;
const PURPOSE_RESAMPLE: u64 = 2;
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

/// Filter state between ticks: the odometry pose at the last processed scan, the
/// sensor model built for the current map version, and scratch buffers.
#[derive(Resource, Default)]
pub struct FilterState {
    /// Odometry at the previous scan's reference time.
    pub last_odometry: Option<Pose2>,
    model: Option<(u64, SensorModel)>,
    /// What `model` was built from: the grid's placement and its obstacle cells.
    model_obstacles: (Option<crate::mapping::GridGeometry>, Vec<bool>),
    log_l: Vec<f64>,
    indices: Vec<usize>,
    scratch: Particles,
}

impl FilterState {
    /// The likelihood field's distance grid, when it is built for map `version`.
    pub(super) fn field_distances(&self, version: u64) -> Option<DistanceField<'_>> {
        match &self.model {
            Some((
                v,
                SensorModel::LikelihoodField {
                    geometry,
                    distance_m,
                    ..
                },
            )) if *v == version => Some(DistanceField {
                geometry,
                distance_m,
            }),
            _ => None,
        }
    }
}

/// The filter's confidence: augmented MCL's averages, the lost state machine and the
/// particles injected this tick (`confidence.rs`).
#[derive(Resource, Default)]
pub struct FilterConfidence(pub Confidence);

/// Moves the particles by the odometry since the previous scan (action model).
fn action_model(
    scan: Res<PreparedScan>,
    clock: Res<TickClock>,
    seed: Res<RunSeed>,
    config: Res<FilterConfig>,
    mut state: ResMut<FilterState>,
    mut particles: ResMut<ParticleSet>,
) {
    if scan.points.is_none() {
        return;
    }
    let odom_ref = scan.odometry;
    if let (Some(from), Some(to)) = (state.last_odometry, odom_ref) {
        predict(
            &mut particles.0,
            &from,
            &to,
            &config.action_model,
            seed.0,
            clock.tick,
        );
    }
    if odom_ref.is_some() {
        state.last_odometry = odom_ref;
    }
}

/// Weighs the particles by the prepared scan against the map (sensor model), and
/// updates augmented MCL's likelihood averages.
fn likelihood(
    scan: Res<PreparedScan>,
    config: Res<FilterConfig>,
    map: Res<OccupancyMap>,
    mut state: ResMut<FilterState>,
    mut confidence: ResMut<FilterConfidence>,
    mut particles: ResMut<ParticleSet>,
    mut health: ResMut<FilterHealth>,
) {
    health.fresh = false;
    let Some(points) = &scan.points else {
        return;
    };
    let state = &mut *state;
    if state.model.as_ref().is_none_or(|(v, _)| *v != map.version) {
        // The model depends on the map only through its obstacle cells. Most scans
        // change log odds but not which cells are obstacles; those keep the model
        // instead of paying for a distance transform (in SLAM it was a third of a
        // replay once the likelihood ran in SIMD).
        // Where they did change, a likelihood field is refreshed around the change
        // (`field_update`, exact) rather than transformed whole.
        let threshold = config.sensor_model.occupied_threshold();
        let (geometry, obstacles) = &mut state.model_obstacles;
        let flags = map.grid.cells.iter().map(|&c| c > threshold);
        let comparable =
            *geometry == Some(map.grid.geometry) && obstacles.len() == map.grid.cells.len();
        let changed = if comparable {
            update_flags(map.grid.geometry.width, obstacles, flags)
        } else {
            *geometry = Some(map.grid.geometry);
            *obstacles = flags.collect();
            None
        };
        let kept = match (&mut state.model, comparable) {
            (Some((version, model)), true) => {
                let ok =
                    changed.is_none_or(|b| model.refresh_field(&config.sensor_model, &map.grid, b));
                if ok {
                    *version = map.version;
                }
                ok
            }
            _ => false,
        };
        if !kept {
            state.model = Some((
                map.version,
                SensorModel::build(&config.sensor_model, &map.grid),
            ));
        }
    }
    let model = &state.model.as_ref().expect("built above").1;
    log_likelihoods_with(
        model,
        &particles.0,
        points,
        config.likelihood_kernel,
        &mut state.log_l,
    );
    let beams = points.hit.iter().filter(|&&h| h).count();
    let ln_w = log_per_beam_likelihood(&particles.0.weight, &state.log_l, beams);
    apply_log_likelihoods(&mut particles.0, &state.log_l);
    let q = &mut health.latest;
    *q = FilterQuality {
        time_s: scan.time_s,
        neff: particles.0.effective_sample_size(),
        log_likelihood_per_beam: ln_w.unwrap_or(f64::NEG_INFINITY),
        ..Default::default()
    };
    let averages = &mut confidence.0.averages;
    if let Some(l) = ln_w {
        averages.update(l.exp(), &config.recovery);
    }
    q.w_slow = averages.w_slow;
    q.w_fast = averages.w_fast;
}

/// Resamples when the policy asks for it, when augmented MCL injects, or when the
/// particle count must change (after a global start, or by KLD sampling).
#[allow(clippy::too_many_arguments)]
fn resample(
    scan: Res<PreparedScan>,
    config: Res<FilterConfig>,
    mode: Res<Mode>,
    clock: Res<TickClock>,
    seed: Res<RunSeed>,
    map: Res<OccupancyMap>,
    mut state: ResMut<FilterState>,
    mut confidence: ResMut<FilterConfidence>,
    mut particles: ResMut<ParticleSet>,
    mut health: ResMut<FilterHealth>,
) {
    let state = &mut *state;
    let conf = &mut confidence.0;
    conf.injected.clear();
    if scan.points.is_none() {
        return;
    }
    let f = &*config;
    let rec = &f.recovery;
    let localizing = *mode == Mode::Localization;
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
    let reseed = localizing && conf.reseed_due(scan.time_s, rec);
    if !(f.resample.should_resample(p) || p_inject > 0.0 || reseed || target != p.len()) {
        q.particles = p.len();
        return;
    }
    let mut rng = stream(seed.0, clock.tick, PURPOSE_RESAMPLE, 0);
    resample_to(p, target, &mut rng, &mut state.indices, &mut state.scratch);
    (q.resampled, q.particles) = (true, p.len());
    if p_inject > 0.0 || reseed {
        let mut rng = stream(seed.0, clock.tick, PURPOSE_INJECT, 0);
        let t = scan.time_s;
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

/// The lost / recovery state machine (`recovery.rs`): the fit and spread of the weighed
/// particles at their mean, and in localization mode the step between Searching,
/// Tracking and Lost; transitions go into the health record.
fn judge_confidence(
    scan: Res<PreparedScan>,
    config: Res<FilterConfig>,
    mode: Res<Mode>,
    map: Res<OccupancyMap>,
    state: Res<FilterState>,
    mut confidence: ResMut<FilterConfidence>,
    particles: Res<ParticleSet>,
    mut health: ResMut<FilterHealth>,
) {
    let Some(points) = &scan.points else {
        return;
    };
    let conf = &mut confidence.0;
    let weighed = conf.weighed(&particles.0);
    // The likelihood field's distances serve for the fit (same map version, cut at
    // 0.5 m, far beyond the fit distance); the report's model has none.
    let field = match &state.model {
        Some((v, SensorModel::LikelihoodField { distance_m, .. })) if *v == map.version => {
            Some(distance_m.as_slice())
        }
        _ => None,
    };
    let localizing = *mode == Mode::Localization;
    let health = &mut *health;
    let q = &mut health.latest;
    let change = conf.judge(
        &weighed,
        points,
        &map.grid,
        map.version,
        field,
        localizing,
        &config.recovery,
        q,
    );
    match change {
        Some(LocalizationState::Tracking) => health.converged_at_s.push(q.time_s),
        Some(LocalizationState::Lost) => health.lost_at_s.push(q.time_s),
        _ => {}
    }
    health.fresh = true;
}

/// Writes the pose estimate: the mean of the weighed particles at each scan, and that
/// estimate carried to the current tick by odometry.
fn estimate_pose(
    scan: Res<PreparedScan>,
    mode: Res<Mode>,
    confidence: Res<FilterConfidence>,
    particles: Res<ParticleSet>,
    mut estimate: ResMut<PoseEstimate>,
) {
    estimate.fresh = false;
    let conf = &confidence.0;
    if scan.points.is_some() {
        estimate.pose = conf.weighed(&particles.0).mean_pose();
        estimate.time_s = scan.time_s;
        estimate.fresh = true;
        let localizing = *mode == Mode::Localization;
        estimate.valid = !localizing || !conf.searching();
        estimate.state = if localizing {
            conf.machine.state
        } else {
            LocalizationState::Tracking
        };
    }
    estimate.carry_forward(scan.odometry, scan.odometry_now);
}

/// The particle filter plugin (SLAM and localization modes).
pub struct LocalizationPlugin {
    particles: Particles,
    config: FilterConfig,
    start: Pose2,
    state: LocalizationState,
}

impl LocalizationPlugin {
    /// The filter with `f`: particles around `start`, or, for a global start (`map`
    /// given), over the map's free space.
    pub fn new(
        f: &FilterConfig,
        start: Pose2,
        global_on: Option<&OccupancyGrid>,
        seed: u64,
    ) -> Self {
        if let Some(map) = global_on {
            let free = FreeSpace::new(map, f.recovery.clearance_m);
            let mut rng = stream(seed, 0, PURPOSE_INJECT, 0);
            return Self {
                particles: free.particles(f.recovery.initial_particles, &mut rng),
                config: *f,
                start,
                state: LocalizationState::Searching,
            };
        }
        let mut rng = stream(seed, 0, PURPOSE_INITIAL, 0);
        let particles = Particles::around_pose(
            f.particles,
            start,
            f.initial_xy_std_m,
            f.initial_theta_std_rad,
            &mut rng,
        );
        Self {
            particles,
            config: *f,
            start,
            state: LocalizationState::Tracking,
        }
    }
}

impl Plugin for LocalizationPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(ParticleSet(self.particles.clone()))
            .insert_resource(self.config)
            .init_resource::<FilterState>()
            .insert_resource(FilterConfidence(Confidence::new(self.state)))
            .init_resource::<FilterHealth>()
            .insert_resource(PoseEstimate {
                pose: self.start,
                pose_now: self.start,
                valid: self.state == LocalizationState::Tracking,
                state: self.state,
                ..Default::default()
            })
            .add_systems(
                Tick,
                (
                    action_model.in_set(RobotSystems::Predict),
                    likelihood.in_set(RobotSystems::Weigh),
                    resample.in_set(RobotSystems::Resample),
                    judge_confidence.in_set(RobotSystems::Confidence),
                    (estimate_pose, super::refine::refine_estimate)
                        .chain()
                        .in_set(RobotSystems::Estimate),
                ),
            );
    }
}

//! Adapts the particle filter to the tick: `Predict` (odometry, scan preparation,
//! action model), `Weigh` (sensor model), `Resample`, `Estimate`.
//!
//! Only the newest scan of a tick is processed (a source delivering faster than 10 Hz
//! has the older ones counted in `CurrentScan::skipped_total`).

use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;

use super::motion_model::predict;
use super::particles::Particles;
use super::resample::resample;
use super::rng::stream;
use super::scan_points::ScanPoints;
use super::sensor_model::{SensorModel, apply_log_likelihoods, log_likelihoods};
use crate::app::{CurrentScan, Mode, PoseEstimate, RunSeed, SensorInbox, StackSetup, TickClock};
use crate::config::StackConfig;
use crate::geometry::{Pose2, StampedPose, interpolate_track};
use crate::mapping::plugin::OccupancyMap;
use crate::schedule::RobotSystems;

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
) {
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
    apply_log_likelihoods(&mut particles.0, &state.log_l);
    state.scans_weighed += 1;
}

/// Resamples when the policy asks for it.
fn resample_particles(
    current: Res<CurrentScan>,
    config: Res<StackConfig>,
    clock: Res<TickClock>,
    seed: Res<RunSeed>,
    mut state: ResMut<FilterState>,
    mut particles: ResMut<ParticleSet>,
) {
    if current.points.is_none()
        || config.mode == Mode::Mapping
        || !config.filter.resample.should_resample(&particles.0)
    {
        return;
    }
    let state = &mut *state;
    let mut rng = stream(seed.0, clock.tick, 2, 0);
    resample(
        &mut particles.0,
        &mut rng,
        &mut state.indices,
        &mut state.scratch,
    );
    state.resamples += 1;
}

/// Writes the pose estimate: the particles' mean (or the known pose in mapping mode),
/// and that estimate carried to the current tick by odometry.
fn estimate_pose(
    current: Res<CurrentScan>,
    config: Res<StackConfig>,
    state: Res<FilterState>,
    particles: Res<ParticleSet>,
    mut estimate: ResMut<PoseEstimate>,
) {
    estimate.fresh = false;
    if current.points.is_some() {
        let pose = match config.mode {
            Mode::Mapping => pose_at(&state.known, current.time_s),
            _ => Some(particles.0.mean_pose()),
        };
        if let Some(pose) = pose {
            estimate.pose = pose;
            estimate.time_s = current.time_s;
            estimate.fresh = true;
            estimate.valid = true;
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
        }
    }
}

impl Plugin for LocalizationPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(ParticleSet(self.particles.clone()))
            .insert_resource(FilterState::default())
            .insert_resource(PoseEstimate {
                pose: self.start,
                pose_now: self.start,
                valid: true,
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

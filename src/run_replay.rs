//! Replaying a recorded log end to end: read the stream, build the same app as a
//! simulated run with the replay source, tick until the log is used up, write the
//! outputs (plus `slam.log`, the estimate in the course's LCM types).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use bevy_app::App;
use bevy_ecs::schedule::LogLevel;
use serde::Serialize;

use crate::app::{CurrentScan, Mode, SensorInbox, StackSetup, build_app, step};
use crate::config::StackConfig;
use crate::geometry::Pose2;
use crate::localization::plugin::ParticleSet;
use crate::mapping::plugin::OccupancyMap;
use crate::output::metrics::error_stats;
use crate::output::record::RunRecord;
use crate::replay::lcm_codec::LcmMessage;
use crate::replay::lcm_log_io::LogWriter;
use crate::replay::lcm_slam_types::{OccupancyGridMsg, ParticleMsg, ParticlesMsg};
use crate::replay::lcm_types::PoseMsg;
use crate::replay::plugin::ReplayPlugin;
use crate::replay::retime::retime_bursts;
use crate::replay::stream::SensorStream;
use crate::run::{resample_track, write_outputs};
use crate::schedule::TICK_PERIOD_S;

/// What to replay and how.
#[derive(Clone, Debug)]
pub struct ReplayOptions {
    /// The stack's parameters (mode, filter, map).
    pub stack: StackConfig,
    /// A map to start from (localization: the map; SLAM: continue on it).
    pub map: Option<crate::mapping::OccupancyGrid>,
    /// The run's seed.
    pub seed: u64,
    /// Output directory.
    pub out_dir: PathBuf,
    /// Show a progress bar.
    pub progress: bool,
    /// Where the robot starts (default: the first odometry pose).
    pub start: Option<Pose2>,
}

/// The figures of a replay, written to `metrics.json`.
#[derive(Clone, Debug, Serialize)]
pub struct ReplayMetrics {
    /// The log.
    pub log: String,
    /// Mode.
    pub mode: Mode,
    /// Seed.
    pub seed: u64,
    /// Particle count.
    pub particles: usize,
    /// Mean position error of the estimate against the reference (TRUE_POSE)
    /// interpolated at each estimate's time, m (`None` without a reference).
    pub pose_error_mean_m: Option<f64>,
    /// Largest position error, m.
    pub pose_error_max_m: Option<f64>,
    /// Standard deviation of the position error, m.
    pub pose_error_std_m: Option<f64>,
    /// Mean heading error, degrees.
    pub heading_error_mean_deg: Option<f64>,
    /// Mean dead-reckoning error at the estimates' times, m.
    pub odometry_error_mean_m: Option<f64>,
    /// Largest dead-reckoning error, m.
    pub odometry_error_max_m: Option<f64>,
    /// The same scores against the reference re-stamped at its sensor's even rate
    /// (`replay::retime`: the drive-square motion capture arrives in bursts).
    pub retimed_reference: Option<RetimedScore>,
    /// Ticks run.
    pub steps: u64,
    /// Recording time replayed, s.
    pub sim_time_s: f64,
    /// Wall-clock time of the run, s.
    pub wall_time_s: f64,
    /// Scans processed.
    pub scans: u64,
    /// Scans skipped (several in one tick).
    pub scans_skipped: u64,
    /// Scans of 100 beams or fewer, not used.
    pub short_scans: usize,
    /// Events of other channels, by channel.
    pub skipped_channels: std::collections::BTreeMap<String, usize>,
    /// Damaged regions of the log.
    pub damage: Vec<String>,
}

/// Builds the replay app: the core plugin set with the replay source.
pub fn build_replay_app(stream: SensorStream, opts: &ReplayOptions, ambiguity: LogLevel) -> App {
    let start = opts
        .start
        .unwrap_or_else(|| stream.odometry.first().map_or(Pose2::default(), |o| o.pose));
    let setup = StackSetup {
        config: opts.stack.clone(),
        start,
        start_known: true,
        seed: opts.seed,
        prior_map: opts.map.clone(),
    };
    build_app(setup, ReplayPlugin::new(stream), ambiguity)
}

/// Pose errors against the re-timed reference.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct RetimedScore {
    /// Mean position error of the estimate, m.
    pub pose_error_mean_m: f64,
    /// Largest position error of the estimate, m.
    pub pose_error_max_m: f64,
    /// Mean dead-reckoning error, m.
    pub odometry_error_mean_m: f64,
    /// Largest dead-reckoning error, m.
    pub odometry_error_max_m: f64,
}

/// Samples at each end of the reference from which `retime_bursts` takes its rate (1 s
/// of a 100 Hz motion capture).
const RETIME_WINDOW: usize = 100;

/// Replays `stream` and writes the outputs; returns the metrics.
pub fn replay(log: &Path, stream: SensorStream, opts: &ReplayOptions) -> Result<ReplayMetrics> {
    let (short_scans, skipped_channels, damage) = (
        stream.short_scans,
        stream.skipped_channels.clone(),
        stream.damage.clone(),
    );
    // One scan a tick: a lidar faster than 10 Hz runs behind, so allow a tick per scan.
    let span = stream.end_time() - stream.start_time();
    let n_scans = stream.scans.len() as u64;
    let mut app = build_replay_app(stream, opts, LogLevel::Warn);
    let max_ticks = (span / TICK_PERIOD_S).ceil() as u64 + n_scans + 2;
    let bar = opts
        .progress
        .then(|| indicatif::ProgressBar::new(max_ticks));
    let started = Instant::now();
    let mut ticks = 0;
    while ticks < max_ticks {
        step(&mut app);
        ticks += 1;
        if let Some(b) = &bar {
            b.set_position(ticks);
        }
        if app.world().resource::<SensorInbox>().finished {
            break;
        }
    }
    let wall_time_s = started.elapsed().as_secs_f64();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    write_outputs(&app, &opts.out_dir)
        .with_context(|| format!("writing outputs to {}", opts.out_dir.display()))?;
    write_slam_log(&app, &opts.out_dir.join("slam.log"))?;
    let w = app.world();
    let record = w.resource::<RunRecord>();
    let has_truth = !record.truth.is_empty();
    let slam = has_truth.then(|| error_stats(&record.estimates, &record.truth));
    let odometry_at_estimates = resample_track(&record.odometry, &record.estimates);
    let odom = has_truth.then(|| error_stats(&odometry_at_estimates, &record.truth));
    let retimed_reference = has_truth.then(|| {
        let mut truth = record.truth.clone();
        retime_bursts(&mut truth, RETIME_WINDOW);
        let (s, o) = (
            error_stats(&record.estimates, &truth),
            error_stats(&odometry_at_estimates, &truth),
        );
        RetimedScore {
            pose_error_mean_m: s.mean_m,
            pose_error_max_m: s.max_m,
            odometry_error_mean_m: o.mean_m,
            odometry_error_max_m: o.max_m,
        }
    });
    let m = ReplayMetrics {
        log: log.display().to_string(),
        mode: opts.stack.mode,
        seed: opts.seed,
        particles: w.resource::<ParticleSet>().0.len(),
        pose_error_mean_m: slam.map(|s| s.mean_m),
        pose_error_max_m: slam.map(|s| s.max_m),
        pose_error_std_m: slam.map(|s| s.std_m),
        heading_error_mean_deg: slam.map(|s| s.heading_mean_deg),
        odometry_error_mean_m: odom.map(|s| s.mean_m),
        odometry_error_max_m: odom.map(|s| s.max_m),
        retimed_reference,
        steps: ticks,
        sim_time_s: ticks as f64 * TICK_PERIOD_S,
        wall_time_s,
        scans: record.estimates.len() as u64,
        scans_skipped: w.resource::<CurrentScan>().skipped_total,
        short_scans,
        skipped_channels,
        damage,
    };
    let path = opts.out_dir.join("metrics.json");
    std::fs::write(&path, serde_json::to_string_pretty(&m)? + "\n")
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(m)
}

/// Writes `slam.log`: SLAM_POSE at every estimate, then the final SLAM_PARTICLES and
/// SLAM_MAP, in the course's types, so the course's tools can read the run.
pub fn write_slam_log(app: &App, path: &Path) -> Result<()> {
    let w = app.world();
    let record = w.resource::<RunRecord>();
    let mut log =
        LogWriter::create(path).with_context(|| format!("creating {}", path.display()))?;
    let micros = |t: f64| (t * 1e6).round() as i64;
    for p in &record.estimates {
        log.write_event(micros(p.t), "SLAM_POSE", &PoseMsg::from_stamped(p).encode())?;
    }
    let t = record.estimates.last().map_or(0.0, |p| p.t);
    let particles = &w.resource::<ParticleSet>().0;
    let msg = ParticlesMsg {
        utime: micros(t),
        particles: (0..particles.len())
            .map(|i| {
                let pose = PoseMsg::from_stamped(&crate::geometry::StampedPose {
                    t,
                    pose: particles.pose(i),
                });
                ParticleMsg {
                    pose,
                    parent_pose: pose,
                    weight: particles.weight[i],
                }
            })
            .collect(),
    };
    log.write_event(micros(t), "SLAM_PARTICLES", &msg.encode())?;
    let map = &w.resource::<OccupancyMap>().grid;
    log.write_event(
        micros(t),
        "SLAM_MAP",
        &OccupancyGridMsg::from_grid(map, micros(t)).encode(),
    )?;
    log.flush()?;
    Ok(())
}

//! The one figures type of every run, simulated, replayed or on the robot, collected
//! from the finished app and written to `metrics.json`.
//!
//! Pose errors are scored against the run's reference poses (the simulator's truth, a
//! log's TRUE_POSE, a CARMEN log's corrected poses), each estimate against the
//! reference interpolated at its time; without a reference they are `null`.

use std::collections::BTreeMap;
use std::path::Path;

use bevy_app::App;
use serde::{Deserialize, Serialize};

use super::coverage::{explored_fraction, reachable_area, wrong_cell_fraction};
use super::localization_csv::{LocalizationMetrics, summarize};
use super::metrics::error_stats;
use super::record::RunRecord;
use crate::control::plugin::{Mission, MissionStatus};
use crate::core::stage_times::{StageCost, StageTimes};
use crate::core::{Mode, PreparedScan};
use crate::exploration::ExplorationState;
use crate::exploration::explorer::LeftFrontier;
use crate::exploration::plugin::Exploration;
use crate::geometry::{Pose2, StampedPose, interpolate_track};
use crate::localization::plugin::{FilterHealth, ParticleSet};
use crate::mapping::OccupancyGrid;
use crate::mapping::plugin::{MapGrowthEvent, MapGrowthLog, OccupancyMap};
use crate::planning::plugin::PathPlan;
use crate::sensor::plausibility::GateCounts;
use crate::sim::faults::FaultStats;
use crate::sim::plugin::SimState;

/// Where a run's sensor data came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Source {
    /// The simulator (`botlab run`).
    Simulator,
    /// A recorded log (`botlab replay`).
    Replay,
    /// The MBot's serial ports (`botlab robot`).
    Robot,
}

/// Pose errors against a re-timed reference.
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

/// Pose errors against the reference moved into the estimate's frame: the estimate
/// starts in its own frame (a replay starts at the log's first odometry pose) and the
/// reference in another (the motion capture's), so the reference is aligned on the
/// estimate's first pose: `ref'(t) = est(t0) ⊕ (ref(t0)⁻¹ ⊕ ref(t))`.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct AlignedScore {
    /// How far the reference's first pose was from the estimate's, m.
    pub first_pose_offset_m: f64,
    /// The heading difference there, degrees.
    pub first_pose_offset_deg: f64,
    /// Mean position error of the estimate against the aligned reference, m.
    pub pose_error_mean_m: f64,
    /// Largest position error, m.
    pub pose_error_max_m: f64,
    /// Mean dead-reckoning error against the aligned reference, m.
    pub odometry_error_mean_m: f64,
    /// Largest dead-reckoning error, m.
    pub odometry_error_max_m: f64,
}

/// Frames whose first poses differ by more than this are told apart (m, rad).
const SAME_FRAME_M: f64 = 0.05;
const SAME_FRAME_RAD: f64 = 0.035;

/// The reference aligned on the estimate's first pose, with the offset found, when
/// the two start in different frames (`None` when they agree, or cannot be compared).
fn aligned_reference(
    estimates: &[StampedPose],
    reference: &[StampedPose],
) -> Option<(f64, f64, Vec<StampedPose>)> {
    let first = estimates.first()?;
    let ref0 = interpolate_track(reference, first.t)
        .or_else(|| (reference.first()?.t > first.t).then(|| reference[0].pose))?;
    let (dm, dth) = (
        first.pose.distance(&ref0),
        crate::geometry::wrap_angle(first.pose.theta - ref0.theta).abs(),
    );
    if dm <= SAME_FRAME_M && dth <= SAME_FRAME_RAD {
        return None;
    }
    let aligned = (reference.iter())
        .map(|p| StampedPose {
            t: p.t,
            pose: first.pose.compose(&ref0.relative(&p.pose)),
        })
        .collect();
    Some((dm, dth.to_degrees(), aligned))
}

/// The records of a log: how many of each kind were read, how many are used, and how
/// many were skipped and why.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RecordCounts {
    /// Records read, by kind (`scans`, `odometry`, `reference poses`, a channel, a CARMEN
    /// line type).
    pub read: BTreeMap<String, usize>,
    /// Records the replay uses, by kind.
    pub used: BTreeMap<String, usize>,
    /// Records skipped, by reason.
    pub skipped: BTreeMap<String, usize>,
}

impl RecordCounts {
    /// Adds `n` to `map[key]` (nothing when `n` is 0).
    pub fn add(map: &mut BTreeMap<String, usize>, key: &str, n: usize) {
        if n > 0 {
            *map.entry(key.to_string()).or_default() += n;
        }
    }

    /// One line: `read ...; used ...; skipped ...`.
    pub fn summary(&self) -> String {
        let list = |m: &BTreeMap<String, usize>| {
            if m.is_empty() {
                "none".to_string()
            } else {
                m.iter()
                    .map(|(k, v)| format!("{v} {k}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        };
        format!(
            "records read: {}; used: {}; skipped: {}",
            list(&self.read),
            list(&self.used),
            list(&self.skipped)
        )
    }
}

/// What a log's reader reported (replay only).
#[derive(Clone, Debug, Default, Serialize)]
pub struct LogFacts {
    /// Records read, used and skipped, and why.
    pub records: RecordCounts,
    /// Scans of 100 beams or fewer, not used.
    pub short_scans: usize,
    /// Events of other channels, by channel.
    pub skipped_channels: BTreeMap<String, usize>,
    /// Damaged regions of the log.
    pub damage: Vec<String>,
    /// What the odometry plausibility gate accepted and rejected.
    pub odometry_gate: GateCounts,
    /// Gaps in the log's stamps the replay skipped over, and how long they were, s.
    pub gaps_skipped: (u64, f64),
    /// The recording time the replay went through, s: from its first record to the
    /// last, less the gaps skipped.
    pub log_time_s: f64,
}

/// What the driver knows of a run beyond the app: its name, source, seed and timing.
#[derive(Clone, Debug)]
pub struct RunFacts {
    /// Scenario name, or the log's path.
    pub name: String,
    /// Where the sensor data came from.
    pub source: Source,
    /// The run's seed.
    pub seed: u64,
    /// The stack's mode.
    pub mode: Mode,
    /// Where the robot started.
    pub start: Pose2,
    /// The robot's radius, m (the reachable area of an exploration is judged with it).
    pub robot_radius_m: f64,
    /// Ticks run.
    pub ticks: u64,
    /// Time the run stands for, s (stepped, or the robot's wall clock).
    pub sim_time_s: f64,
    /// Wall-clock time of the run (not of the output writing), s.
    pub wall_time_s: f64,
    /// Ticks longer than the period (the robot's wall clock only).
    pub overruns: Option<u64>,
    /// The longest tick, ms.
    pub longest_tick_ms: f64,
    /// The reference re-stamped at its sensor's even rate (replay of a burst-stamped
    /// motion capture), to score against as well.
    pub retimed_reference: Option<Vec<StampedPose>>,
    /// What the log's reader reported (replay only).
    pub log: Option<LogFacts>,
    /// The simulator was given faults (their figures go into the metrics).
    pub with_faults: bool,
    /// What the reference poses are, for the summary (`TRUE_POSE`, "the simulator's
    /// truth", "the log's corrected laser poses").
    pub reference: String,
    /// The run was stopped by a signal before it ended (the outputs are what it had).
    pub partial: bool,
}

impl RunFacts {
    /// The facts of a run on stepped time named `name`, from its loop's figures; no
    /// re-timed reference, no log facts, no faults (set those fields after).
    pub fn stepped(name: String, source: Source, seed: u64, mode: Mode, ticks: u64) -> Self {
        Self {
            name,
            source,
            seed,
            mode,
            start: Pose2::default(),
            robot_radius_m: 0.0,
            ticks,
            sim_time_s: ticks as f64 * crate::core::schedule::TICK_PERIOD_S,
            wall_time_s: 0.0,
            overruns: None,
            longest_tick_ms: 0.0,
            retimed_reference: None,
            log: None,
            with_faults: false,
            reference: "the reference".into(),
            partial: false,
        }
    }
}

/// The figures of a run, written to `metrics.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Metrics {
    /// Scenario name, or the log's path.
    pub name: String,
    /// True when a signal (Ctrl-C, SIGTERM) stopped the run before it ended: the
    /// figures and files are those of the ticks run so far.
    pub partial: bool,
    /// Where the sensor data came from.
    pub source: Source,
    /// The stack's mode.
    pub mode: Mode,
    /// Seed used.
    pub seed: u64,
    /// Particle count at the end (0 in mapping mode).
    pub particles: usize,
    /// What the pose errors are scored against (`null` fields below when there is
    /// nothing to score against, or in mapping mode, whose estimate is its input).
    pub scored_against: Option<String>,
    /// Why the pose errors are `null`, when they are.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub not_scored: Option<String>,
    /// Mean position error of the estimate against the reference, m.
    pub pose_error_mean_m: Option<f64>,
    /// Largest position error, m.
    pub pose_error_max_m: Option<f64>,
    /// Standard deviation of the position error, m.
    pub pose_error_std_m: Option<f64>,
    /// Mean heading error, degrees.
    pub heading_error_mean_deg: Option<f64>,
    /// Mean dead-reckoning position error at the same times, m.
    pub odometry_error_mean_m: Option<f64>,
    /// Largest dead-reckoning position error, m.
    pub odometry_error_max_m: Option<f64>,
    /// The same scores against the reference re-stamped at its sensor's even rate
    /// (`replay::retime`: the drive-square motion capture arrives in bursts).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub retimed_reference: Option<RetimedScore>,
    /// The same scores after aligning the reference on the estimate's first pose, when
    /// the two start in different frames (the raw scores above then measure the frames'
    /// offset, not the estimate).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub aligned_first_pose: Option<AlignedScore>,
    /// Ticks run.
    pub steps: u64,
    /// Time the run stands for, s.
    pub sim_time_s: f64,
    /// Wall-clock time of the run (not of the output writing), s.
    pub wall_time_s: f64,
    /// How many times faster than real time the run went: `sim_time_s / wall_time_s`
    /// (about 1 on the robot's wall clock), for a replay `log_time_s / wall_time_s`.
    pub speed_x_real_time: f64,
    /// Ticks longer than the period (on the robot's wall clock).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub overruns: Option<u64>,
    /// The longest tick, ms.
    pub longest_tick_ms: f64,
    /// Wall time per tick of each stage, in stage order (the cost of each algorithm).
    pub stage_ms: Vec<StageCost>,
    /// The map when the run ended: its size and cells (it grows with the world).
    pub map_size: MapSize,
    /// Each growth of the map (empty: it kept its size).
    #[serde(skip_serializing_if = "Vec::is_empty", default)]
    pub map_growth: Vec<MapGrowthEvent>,
    /// Scans that reached the edge of the map at its largest size (`map.grow`): the
    /// world is larger than the map can be.
    #[serde(skip_serializing_if = "is_zero", default)]
    pub map_scans_cut: u64,
    /// The process's peak resident memory, MiB (Linux; the whole process, so in a suite
    /// of several arenas at once it is the suite's peak so far).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_rss_mib: Option<f64>,
    /// Scans processed.
    pub scans: u64,
    /// Scans skipped (several in one tick).
    pub scans_skipped: u64,
    /// Collision episodes of the simulated robot (simulator only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub collisions: Option<u64>,
    /// The task's end state.
    pub mission_status: MissionStatus,
    /// Waypoints reached of those given.
    pub waypoints_reached: usize,
    /// Waypoints given.
    pub waypoints_total: usize,
    /// Exploration only: the share of the true world's reachable free area the map
    /// knows to be free (simulator only).
    pub explored_fraction: Option<f64>,
    /// Exploration only: the share of the map's known cells that are wrong against the
    /// true world by more than a cell (`coverage::wrong_cell_fraction`; simulator only).
    pub wrong_cell_fraction: Option<f64>,
    /// Exploration only: distance from the true final position to the start, m.
    pub home_error_m: Option<f64>,
    /// Exploration only: the explorer's final state.
    pub exploration_state: Option<ExplorationState>,
    /// Exploration only: the frontiers left when exploring ended, with their centroids
    /// and whether the planner reaches them (reachable ones were given up: the state is
    /// then `FrontiersUnreachable`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frontiers_left: Option<Vec<LeftFrontier>>,
    /// Exploration only: frontier targets driven to.
    pub frontier_targets: Option<u32>,
    /// Exploration only: why the robot did not get home, when it did not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub home_failure: Option<String>,
    /// Paths planned (first plans and replans).
    pub plans: u64,
    /// The filter's confidence: convergence, lost episodes, injection, particle counts.
    pub localization: LocalizationMetrics,
    /// What the simulator's faults did (None without faults).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub faults: Option<FaultStats>,
    /// Scans of 100 beams or fewer, not used (replay only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub short_scans: Option<usize>,
    /// Events of other channels, by channel (replay only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub skipped_channels: Option<BTreeMap<String, usize>>,
    /// Damaged regions of the log (replay only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damage: Option<Vec<String>>,
    /// The log's records read, used and skipped, and why (replay only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub records: Option<RecordCounts>,
    /// Odometry the plausibility gate accepted and rejected, by reason (replay only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub odometry_gate: Option<GateCounts>,
    /// Gaps of more than `replay::plugin::MAX_IDLE_S` in the log's stamps that the replay
    /// skipped over (replay only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gaps_skipped: Option<u64>,
    /// The recording time those gaps spanned, s (replay only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gaps_skipped_s: Option<f64>,
    /// The recording time the replay went through, s (replay only): from its first
    /// record to the last, less the gaps skipped. `sim_time_s` counts ticks, which a
    /// lidar faster than 10 Hz makes more than the log's span.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub log_time_s: Option<f64>,
}

impl Metrics {
    /// True when the task failed: a collision, waypoints not all reached, or an
    /// exploration that did not complete (a replay, which has no task, never fails).
    pub fn task_failed(&self) -> bool {
        let collided = self.collisions.is_some_and(|c| c > 0);
        let exploration = self
            .exploration_state
            .is_some_and(|s| s != ExplorationState::Completed);
        let waypoints = self.exploration_state.is_none()
            && self.mission_status == MissionStatus::Running
            && self.waypoints_total > 0;
        collided || exploration || waypoints
    }
}

/// Interpolates `track` at the times of `at` (skipping times outside it).
pub fn resample_track(track: &[StampedPose], at: &[StampedPose]) -> Vec<StampedPose> {
    at.iter()
        .filter_map(|p| interpolate_track(track, p.t).map(|pose| StampedPose { t: p.t, pose }))
        .collect()
}

/// The figures of a finished run.
pub fn collect_metrics(app: &App, facts: &RunFacts) -> Metrics {
    let w = app.world();
    let record = w.resource::<RunRecord>();
    let not_scored = if facts.mode == Mode::Mapping {
        Some("mapping mode: the estimate is the known poses, its own input".to_string())
    } else if record.truth.is_empty() {
        Some("no reference poses".to_string())
    } else if record.estimates.is_empty() {
        Some("no estimate".to_string())
    } else {
        None
    };
    let scored = not_scored.is_none();
    let odometry_at_estimates = resample_track(&record.odometry, &record.estimates);
    let slam = scored.then(|| error_stats(&record.estimates, &record.truth));
    let odom = scored.then(|| error_stats(&odometry_at_estimates, &record.truth));
    let aligned_first_pose = scored
        .then(|| aligned_reference(&record.estimates, &record.truth))
        .flatten()
        .map(|(dm, ddeg, truth)| {
            let (s, o) = (
                error_stats(&record.estimates, &truth),
                error_stats(&odometry_at_estimates, &truth),
            );
            AlignedScore {
                first_pose_offset_m: dm,
                first_pose_offset_deg: ddeg,
                pose_error_mean_m: s.mean_m,
                pose_error_max_m: s.max_m,
                odometry_error_mean_m: o.mean_m,
                odometry_error_max_m: o.max_m,
            }
        });
    let retimed_reference = facts
        .retimed_reference
        .as_ref()
        .filter(|_| scored)
        .map(|truth| {
            let (s, o) = (
                error_stats(&record.estimates, truth),
                error_stats(&odometry_at_estimates, truth),
            );
            RetimedScore {
                pose_error_mean_m: s.mean_m,
                pose_error_max_m: s.max_m,
                odometry_error_mean_m: o.mean_m,
                odometry_error_max_m: o.max_m,
            }
        });
    let mission = w.resource::<Mission>();
    let explorer = w.resource::<Exploration>().0.as_ref();
    let sim = w.get_resource::<SimState>();
    let map = &w.resource::<OccupancyMap>().grid;
    let health = w
        .get_resource::<FilterHealth>()
        .cloned()
        .unwrap_or_default();
    let log = facts.log.clone();
    Metrics {
        name: facts.name.clone(),
        partial: facts.partial,
        source: facts.source,
        mode: facts.mode,
        seed: facts.seed,
        particles: w.get_resource::<ParticleSet>().map_or(0, |p| p.0.len()),
        scored_against: scored.then(|| facts.reference.clone()),
        not_scored,
        pose_error_mean_m: slam.map(|s| s.mean_m),
        pose_error_max_m: slam.map(|s| s.max_m),
        pose_error_std_m: slam.map(|s| s.std_m),
        heading_error_mean_deg: slam.map(|s| s.heading_mean_deg),
        odometry_error_mean_m: odom.map(|s| s.mean_m),
        odometry_error_max_m: odom.map(|s| s.max_m),
        retimed_reference,
        aligned_first_pose,
        steps: facts.ticks,
        sim_time_s: facts.sim_time_s,
        wall_time_s: facts.wall_time_s,
        speed_x_real_time: if facts.wall_time_s > 0.0 {
            log.as_ref().map_or(facts.sim_time_s, |l| l.log_time_s) / facts.wall_time_s
        } else {
            0.0
        },
        overruns: facts.overruns,
        longest_tick_ms: facts.longest_tick_ms,
        stage_ms: w.resource::<StageTimes>().costs(),
        map_size: MapSize::of(map),
        map_growth: w.resource::<MapGrowthLog>().events.clone(),
        map_scans_cut: w.resource::<MapGrowthLog>().scans_cut,
        peak_rss_mib: peak_rss_mib(),
        scans: record.estimates.len() as u64,
        scans_skipped: w.resource::<PreparedScan>().skipped_total,
        collisions: sim.map(|s| s.sim.collision_count()),
        mission_status: mission.status,
        waypoints_reached: mission.index.min(mission.waypoints.len()),
        waypoints_total: mission.waypoints.len(),
        explored_fraction: explorer.zip(sim).map(|(_, s)| {
            let world = &s.sim.world().grid;
            let reach = reachable_area(world, &facts.start, facts.robot_radius_m);
            explored_fraction(world, &reach, map)
        }),
        wrong_cell_fraction: explorer
            .zip(sim)
            .map(|(_, s)| wrong_cell_fraction(&s.sim.world().grid, map)),
        home_error_m: explorer
            .and_then(|_| record.truth.last())
            .map(|p| p.pose.distance(&facts.start)),
        exploration_state: explorer.map(|e| e.state),
        frontiers_left: explorer.map(|e| e.given_up.clone()),
        frontier_targets: explorer.map(|e| e.targets_chosen),
        home_failure: explorer.and_then(|e| e.home_failure.as_ref().map(|f| f.to_string())),
        plans: w.resource::<PathPlan>().plans,
        localization: summarize(&health, &record.quality, &record.estimates, &record.truth),
        faults: sim
            .filter(|_| facts.with_faults)
            .map(|s| s.sim.fault_stats().clone()),
        short_scans: log.as_ref().map(|l| l.short_scans),
        skipped_channels: log.as_ref().map(|l| l.skipped_channels.clone()),
        damage: log.as_ref().map(|l| l.damage.clone()),
        records: log.as_ref().map(|l| l.records.clone()),
        odometry_gate: log.as_ref().map(|l| l.odometry_gate.clone()),
        gaps_skipped: log.as_ref().map(|l| l.gaps_skipped.0),
        gaps_skipped_s: log.as_ref().map(|l| l.gaps_skipped.1),
        log_time_s: log.map(|l| l.log_time_s),
    }
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

/// A map's extent and cell count.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapSize {
    /// Width, m.
    pub width_m: f64,
    /// Height, m.
    pub height_m: f64,
    /// Cells.
    pub cells: usize,
}

impl MapSize {
    /// The extent of `grid`.
    pub fn of(grid: &OccupancyGrid) -> Self {
        let g = grid.geometry;
        Self {
            width_m: g.width as f64 * g.meters_per_cell,
            height_m: g.height as f64 * g.meters_per_cell,
            cells: g.len(),
        }
    }
}

/// The process's peak resident set (`VmHWM` of `/proc/self/status`), MiB.
fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

/// Writes `metrics.json` into `dir`.
pub fn write_metrics(metrics: &Metrics, dir: &Path) -> anyhow::Result<()> {
    use anyhow::Context;
    let path = dir.join("metrics.json");
    std::fs::write(&path, serde_json::to_string_pretty(metrics)? + "\n")
        .with_context(|| format!("writing {}", path.display()))
}

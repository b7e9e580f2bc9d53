//! `botlab replay`: a recorded log through the same stack as a simulated run, with the
//! replay source in place of the simulator, on stepped time until the log is used up;
//! then the outputs; `slam.log` (the estimate in the course's LCM types) is written as
//! it goes.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use anyhow::{Context, Result};
use bevy_app::App;
use bevy_ecs::schedule::LogLevel;

use super::hooks::Hooks;
use super::tick_loop::{Clock, Ended, StopWhen, finish_bar, progress_bar, run_loop};
use crate::app::{StackSetup, build_app};
use crate::config::StackConfig;
use crate::core::schedule::TICK_PERIOD_S;
use crate::geometry::Pose2;
use crate::output::files::{clear_outputs, write_outputs};
use crate::output::record::RunRecord;
use crate::output::report::{
    LogFacts, Metrics, RecordCounts, RunFacts, Source, collect_metrics, write_metrics,
};
use crate::output::slam_log::SlamLog;
use crate::replay::open::{LogFormat, OpenedLog};
use crate::replay::plugin::{MAX_IDLE_TICKS, ReplayPlugin, ReplayState};
use crate::replay::retime::retime_bursts;
use crate::replay::stream::SensorStream;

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

/// Samples at each end of the reference from which `retime_bursts` takes its rate (1 s
/// of a 100 Hz motion capture).
const RETIME_WINDOW: usize = 100;

/// The setup of a replay: the options' stack from the start pose (default: the first
/// odometry pose), no task.
pub fn replay_setup(stream: &SensorStream, opts: &ReplayOptions) -> StackSetup {
    let start = opts
        .start
        .unwrap_or_else(|| stream.odometry.first().map_or(Pose2::default(), |o| o.pose));
    StackSetup {
        config: opts.stack.clone(),
        start,
        start_known: true,
        seed: opts.seed,
        prior_map: opts.map.clone(),
        task: None,
    }
}

/// Builds the replay app: the core plugin set with the replay source.
pub fn build_replay_app(stream: SensorStream, opts: &ReplayOptions, ambiguity: LogLevel) -> App {
    let setup = replay_setup(&stream, opts);
    build_app(&setup, ReplayPlugin::new(stream), ambiguity)
}

/// The most ticks a replay of `stream` takes, whatever its stamps: the smaller of its
/// span plus a tick per scan (a lidar faster than 10 Hz runs behind, one scan a tick),
/// and a bound from its record counts: every tick delivers a scan or odometry, or waits
/// at most [`MAX_IDLE_TICKS`] before the source skips ahead to the next; plus two.
pub fn replay_tick_limit(stream: &SensorStream) -> u64 {
    let span = stream.end_time() - stream.start_time();
    let by_span = if span.is_finite() {
        ((span.max(0.0) / TICK_PERIOD_S).ceil() as u64).saturating_add(stream.scans.len() as u64)
    } else {
        u64::MAX
    };
    let records = (stream.scans.len() + stream.odometry.len()) as u64;
    let by_records = records.saturating_mul(MAX_IDLE_TICKS + 1);
    by_span.min(by_records).saturating_add(2)
}

/// What a replay replays: the stream, what its reader counted, and what its reference
/// poses are.
#[derive(Clone, Debug)]
pub struct ReplayInput {
    /// The sensor stream.
    pub stream: SensorStream,
    /// Records read, used and skipped.
    pub records: RecordCounts,
    /// What the stream's reference poses are (for the summary and `metrics.json`).
    pub reference: String,
    /// Score also against the reference re-stamped at its sensor's even rate (a
    /// motion capture stamped on arrival, in bursts).
    pub retime_reference: bool,
}

impl From<SensorStream> for ReplayInput {
    /// A course LCM stream: TRUE_POSE, re-timed too.
    fn from(stream: SensorStream) -> Self {
        Self {
            stream,
            records: RecordCounts::default(),
            reference: "TRUE_POSE".into(),
            retime_reference: true,
        }
    }
}

impl From<OpenedLog> for ReplayInput {
    fn from(log: OpenedLog) -> Self {
        let (reference, retime_reference) = match log.format {
            LogFormat::Lcm => ("TRUE_POSE", true),
            LogFormat::Carmen => ("the log's corrected laser poses", false),
            LogFormat::Recording => ("the recorded truth", false),
        };
        Self {
            stream: log.stream,
            records: log.counts,
            reference: reference.into(),
            retime_reference,
        }
    }
}

/// Replays `input` and writes the outputs; returns the metrics.
pub fn replay(log: &Path, input: impl Into<ReplayInput>, opts: &ReplayOptions) -> Result<Metrics> {
    replay_until(log, input, opts, None)
}

/// [`replay`], stopping after the tick in progress when `stop` is raised (a signal
/// handler's): the outputs so far are written, `partial` in the metrics. The output
/// folder's files of an earlier run are removed first ([`clear_outputs`]).
pub fn replay_until(
    log: &Path,
    input: impl Into<ReplayInput>,
    opts: &ReplayOptions,
    stop: Option<&AtomicBool>,
) -> Result<Metrics> {
    replay_with(log, input, opts, stop, &mut Hooks::default())
}

/// [`replay_until`] with `hooks`: observers hear every tick (and may steer the run between
/// ticks), and the pace, if any, spaces the ticks on the wall clock.
pub fn replay_with(
    log: &Path,
    input: impl Into<ReplayInput>,
    opts: &ReplayOptions,
    stop: Option<&AtomicBool>,
    hooks: &mut Hooks,
) -> Result<Metrics> {
    let ReplayInput {
        stream,
        records,
        reference,
        retime_reference,
    } = input.into();
    let mut facts_log = LogFacts {
        records,
        short_scans: stream.short_scans,
        skipped_channels: stream.skipped_channels.clone(),
        damage: stream.damage.clone(),
        odometry_gate: stream.odometry_gate.clone(),
        gaps_skipped: (0, 0.0),
        log_time_s: 0.0,
    };
    clear_outputs(&opts.out_dir)?;
    let max_ticks = replay_tick_limit(&stream);
    let setup = replay_setup(&stream, opts);
    let mut app = build_app(&setup, ReplayPlugin::new(stream), LogLevel::Warn);
    let label = log
        .file_name()
        .map_or("replay".into(), |n| n.to_string_lossy().into_owned());
    let bar = progress_bar(opts.progress, &label, max_ticks);
    let pace = hooks.pace.clone();
    let stop = StopWhen {
        max_ticks: Some(max_ticks),
        source_finished: true,
        flag: stop,
        pace: pace.as_deref(),
        paced_time: Some(|app, due_s| app.world().resource::<ReplayState>().paced_s(due_s)),
        ..Default::default()
    };
    let mut slam_log = SlamLog::create(&opts.out_dir.join("slam.log"))?;
    let report = run_loop(&mut app, Clock::Stepped, &stop, |app, t| {
        if let Some(b) = &bar {
            b.set_position(t.ticks);
        }
        slam_log.after_tick(app);
        hooks.after_tick(app, t)
    });
    finish_bar(bar, report.ticks);
    write_outputs(&app, &opts.out_dir)
        .with_context(|| format!("writing outputs to {}", opts.out_dir.display()))?;
    slam_log.finish(&app)?;
    let state = app.world().resource::<ReplayState>();
    facts_log.gaps_skipped = (state.gaps_skipped, state.skipped_s);
    let span_s = state.stream.end_time() - state.stream.start_time();
    facts_log.log_time_s = (span_s - state.skipped_s).max(0.0);
    let truth = &app.world().resource::<RunRecord>().truth;
    let retimed = (retime_reference && !truth.is_empty()).then(|| {
        let mut t = truth.clone();
        retime_bursts(&mut t, RETIME_WINDOW);
        t
    });
    let facts = RunFacts {
        start: setup.start,
        robot_radius_m: opts.stack.planning.robot_radius_m,
        wall_time_s: report.wall_time_s,
        longest_tick_ms: report.longest_tick_s * 1e3,
        retimed_reference: retimed,
        log: Some(facts_log),
        reference,
        partial: report.ended == Ended::Stopped,
        ..RunFacts::stepped(
            log.display().to_string(),
            Source::Replay,
            opts.seed,
            opts.stack.mode,
            report.ticks,
        )
    };
    let m = collect_metrics(&app, &facts);
    write_metrics(&m, &opts.out_dir)?;
    hooks.finished(&mut app, &report);
    Ok(m)
}

//! Driving the real robot (`botlab robot`): start the serial threads and the recorder,
//! build the same app as a simulated run with the hardware source, and tick it at
//! 10 Hz on the wall clock (the one place that follows it) until the task is done, the
//! time is up or a stop is asked for; then stop the robot and close the log.
//!
//! A tick that takes longer than its period is counted and reported; the next tick then
//! starts at once and the schedule does not try to catch up (no bursts of ticks).
//! Whatever ends the run (task done, Ctrl-C, an error, a panic) goes through
//! [`Threads`]'s drop, which sets the stop flag and waits for the threads: the board
//! thread's last write is a zero velocity, the lidar's a STOP with the motor off.

use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::thread::JoinHandle;
use std::time::Duration;

use anyhow::{Context, Result};
use bevy_app::App;
use bevy_ecs::schedule::LogLevel;

use super::hooks::Hooks;
use super::tick_loop::{Clock, StopWhen, run_loop};
use crate::app::{StackSetup, build_app};
use crate::control::plugin::{Mission, MissionStatus};
use crate::control::task::Task;
use crate::core::Mode;
use crate::core::schedule::TICK_PERIOD_S;
use crate::hardware::board_link::run_board;
use crate::hardware::config::HardwareConfig;
use crate::hardware::lidar_link::run_lidar;
use crate::hardware::plugin::{HardwarePlugin, HardwareStatus};
use crate::hardware::ports::{LinkContext, LinkCounters, Shared, spawn_link};
use crate::hardware::recorder::{RecordSummary, Recorder};
use crate::mapping::OccupancyGrid;

/// What the robot does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RobotTask {
    /// Frontier exploration with SLAM, then home.
    Explore,
    /// The config's Looper laps, with SLAM (or localization with a map).
    Looper,
    /// Localize on the map and stay put (until stopped).
    Localize,
}

/// How to run.
#[derive(Clone, Debug)]
pub struct RobotOptions {
    /// The task.
    pub task: RobotTask,
    /// A map (required for `Localize`; with `Looper`, localizes on it instead of SLAM).
    pub map: Option<OccupancyGrid>,
    /// The LCM log of everything received.
    pub log: PathBuf,
    /// Stop after this long, s (`None`: when the task is done or on a stop signal).
    pub max_duration_s: Option<f64>,
    /// Inputs and commands over LCM at this URL, in this profile, instead of the
    /// serial ports (`--over-lcm`; `None`: the serial ports).
    pub over_lcm: Option<(crate::lcm::udpm::UdpmUrl, crate::lcm::profile::LcmProfile)>,
}

/// What a run did.
#[derive(Clone, Debug)]
pub struct RobotReport {
    /// Ticks run.
    pub ticks: u64,
    /// Ticks that took longer than the period.
    pub overruns: u64,
    /// The longest tick, s.
    pub longest_tick_s: f64,
    /// The mission's end state.
    pub mission_status: MissionStatus,
    /// The links' counters.
    pub counters: LinkCounters,
    /// What was recorded.
    pub record: RecordSummary,
    /// Wall time of the run, s.
    pub wall_time_s: f64,
}

/// The serial threads; dropping this stops the robot and waits for them.
struct Threads {
    shared: Shared,
    handles: Vec<JoinHandle<()>>,
}

impl Drop for Threads {
    fn drop(&mut self) {
        self.shared.safety.stop.store(true, Ordering::Release);
        for h in self.handles.drain(..) {
            let _ = h.join();
        }
    }
}

/// Runs the robot until the task is done, `max_duration_s`, or `shared`'s stop flag
/// (set it from a signal handler). Returns the app (for outputs) and the report.
pub fn run_robot(
    cfg: &HardwareConfig,
    opts: &RobotOptions,
    shared: Shared,
) -> Result<(App, RobotReport)> {
    run_robot_with(cfg, opts, shared, &mut Hooks::default())
}

/// [`run_robot`] with `hooks`' observers hearing every tick (a view, whose requests are
/// applied between ticks; a live LCM publisher). Their `finished` comes when the loop
/// has ended and the robot is stopped, before the caller writes the outputs. The pace
/// is ignored: the robot runs on the wall clock.
pub fn run_robot_with(
    cfg: &HardwareConfig,
    opts: &RobotOptions,
    shared: Shared,
    hooks: &mut Hooks,
) -> Result<(App, RobotReport)> {
    let mut stack = cfg.stack.clone();
    if stack.mode == Mode::Mapping {
        anyhow::bail!("stack.mode Mapping needs known poses, which the robot does not have");
    }
    match (opts.task, &opts.map) {
        (RobotTask::Localize, None) => anyhow::bail!("--task localize needs --map FILE"),
        (RobotTask::Explore, Some(_)) => {
            anyhow::bail!("--task explore builds its own map: drop --map")
        }
        (RobotTask::Localize | RobotTask::Looper, Some(_)) => stack.mode = Mode::Localization,
        _ => {}
    }
    stack
        .validate()
        .map_err(anyhow::Error::msg)
        .context("stack")?;
    let recorder = Recorder::start(&opts.log, Duration::from_secs_f64(cfg.log_flush_period_s))
        .with_context(|| format!("creating the log {}", opts.log.display()))?;
    let (tx, rx) = crossbeam_channel::unbounded();
    let mut threads = Threads {
        shared: shared.clone(),
        handles: Vec::new(),
    };
    let ctx = LinkContext {
        cfg: cfg.clone(),
        shared: shared.clone(),
        events: tx,
        log: recorder.tx.clone(),
    };
    match opts.over_lcm {
        None => {
            threads
                .handles
                .push(spawn_link("mbot-board", ctx.clone(), run_board)?);
            threads.handles.push(spawn_link("rplidar", ctx, run_lidar)?);
        }
        Some((url, profile)) => threads.handles.push(
            std::thread::Builder::new()
                .name("lcm-link".into())
                .spawn(move || crate::hardware::lcm_link::run_lcm_link(ctx, url, profile))?,
        ),
    }
    let task = match opts.task {
        RobotTask::Looper => Some(Task::Looper {
            laps: cfg.looper.laps,
            side_m: cfg.looper.side_m,
        }),
        RobotTask::Explore => Some(Task::Explore),
        RobotTask::Localize => None,
    };
    let setup = StackSetup {
        config: stack,
        start: cfg.start,
        // The robot is placed at the configured start (global localization on the
        // robot is left to a later change).
        start_known: true,
        seed: cfg.seed,
        prior_map: opts.map.clone(),
        task,
    };
    let mut app = build_app(
        &setup,
        HardwarePlugin::new(rx, shared.clone()),
        LogLevel::Warn,
    );
    let stop = StopWhen {
        max_wall_s: opts.max_duration_s,
        task_done: opts.task != RobotTask::Localize,
        flag: Some(&shared.safety.stop),
        ..Default::default()
    };
    let period_ms = TICK_PERIOD_S * 1e3;
    let report = run_loop(&mut app, Clock::Wall, &stop, |app, t| {
        for (device, up, msg) in app
            .world_mut()
            .resource_mut::<HardwareStatus>()
            .changes
            .drain(..)
        {
            match up {
                true => eprintln!("{device:?} port open"),
                false => eprintln!("{device:?} port down: {msg} (robot held still; retrying)"),
            }
        }
        if t.took_s > TICK_PERIOD_S && (t.overruns <= 10 || t.overruns % 100 == 0) {
            eprintln!(
                "tick {} overran: {:.0} ms for a {period_ms:.0} ms period ({} so far)",
                t.ticks,
                t.took_s * 1e3,
                t.overruns
            );
        }
        hooks.after_tick(app, t)
    });
    drop(threads);
    hooks.finished(&mut app, &report);
    let record = recorder.finish();
    hooks.finished(&mut app, &report);
    let report = RobotReport {
        ticks: report.ticks,
        overruns: report.overruns,
        longest_tick_s: report.longest_tick_s,
        mission_status: app.world().resource::<Mission>().status,
        counters: shared.counters(),
        record,
        wall_time_s: report.wall_time_s,
    };
    Ok((app, report))
}

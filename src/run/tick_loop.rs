//! The one tick loop of every driver: advance the clock, run the [`Tick`] schedule,
//! watch the stop conditions; on the robot, wait for the wall clock between ticks.
//!
//! A tick that takes longer than its period is counted; on the wall clock the next tick
//! then starts at once and the loop does not try to catch up (no bursts of ticks).
//! Wall-clock time is read here and nowhere in the algorithms: systems see only
//! [`TickClock`].

use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use bevy_app::App;

use super::hooks::{Pace, Pacer};
use crate::control::plugin::{Mission, MissionStatus};
use crate::core::schedule::{TICK_PERIOD_S, Tick};
use crate::core::{SensorInbox, TickClock};
use crate::exploration::plugin::Exploration;

/// Ticks run after the task ends, so the robot comes to rest (one second).
pub const SETTLE_TICKS: u32 = 10;

/// What time a tick stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Clock {
    /// Stepped time: tick `k` is at `k` periods, run as fast as the CPU allows.
    Stepped,
    /// The wall clock since the loop started, one tick a period (the robot).
    Wall,
}

/// When the loop ends (whichever comes first).
#[derive(Clone, Debug, Default)]
pub struct StopWhen<'a> {
    /// After this many ticks.
    pub max_ticks: Option<u64>,
    /// After this much wall time, s.
    pub max_wall_s: Option<f64>,
    /// [`SETTLE_TICKS`] after the task is over (see [`task_finished`]).
    pub task_done: bool,
    /// When the source has nothing more to deliver (the end of a log).
    pub source_finished: bool,
    /// When this flag is raised (a signal handler's).
    pub flag: Option<&'a AtomicBool>,
    /// The pace of a stepped clock (none: as fast as possible). Ignored on the wall
    /// clock, which is real time already.
    pub pace: Option<&'a Pace>,
    /// When the tick due at a stepped time is shown on the pace's clock (none: at that
    /// time; a replay's: at the time of the scan it delivers).
    pub paced_time: Option<fn(&App, f64) -> f64>,
}

/// How the loop went.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ended {
    /// The task was over and the robot settled.
    TaskDone,
    /// The source ran out.
    SourceFinished,
    /// The tick or wall-time limit.
    Limit,
    /// The stop flag, or the observer.
    Stopped,
}

/// A finished loop's figures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopReport {
    /// Ticks run.
    pub ticks: u64,
    /// Wall time of the loop, s.
    pub wall_time_s: f64,
    /// The time the last tick stood for, s.
    pub sim_time_s: f64,
    /// Ticks that took longer than the period.
    pub overruns: u64,
    /// The longest tick, s.
    pub longest_tick_s: f64,
    /// Why it ended.
    pub ended: Ended,
}

/// What the observer hears after each tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TickInfo {
    /// Ticks run so far (this one included).
    pub ticks: u64,
    /// How long this tick's schedule took, s.
    pub took_s: f64,
    /// Ticks that overran so far.
    pub overruns: u64,
}

/// True when the task is over: exploration completed or failed, or (for waypoint
/// tasks) the mission is no longer running.
pub fn task_finished(app: &App) -> bool {
    match app.world().resource::<Exploration>().state() {
        Some(state) => state.is_final(),
        None => app.world().resource::<Mission>().status != MissionStatus::Running,
    }
}

/// Advances stepped time by one period and runs one tick (for tests and tools that
/// drive an app tick by tick).
pub fn step(app: &mut App) {
    {
        let mut clock = app.world_mut().resource_mut::<TickClock>();
        clock.tick += 1;
        clock.time_s = clock.tick as f64 * TICK_PERIOD_S;
    }
    app.world_mut().run_schedule(Tick);
}

/// Runs `app` tick by tick on `clock` until `stop` says so. `observer` hears each tick
/// (progress, link reports, benchmark timing) and may end the loop.
pub fn run_loop(
    app: &mut App,
    clock: Clock,
    stop: &StopWhen<'_>,
    mut observer: impl FnMut(&mut App, &TickInfo) -> ControlFlow<()>,
) -> LoopReport {
    let period = Duration::from_secs_f64(TICK_PERIOD_S);
    let started = Instant::now();
    let mut next = started + period;
    let (mut ticks, mut overruns, mut longest) = (0u64, 0u64, 0.0f64);
    let mut settle: Option<u32> = None;
    let mut pacer = stop
        .pace
        .filter(|_| clock == Clock::Stepped)
        .map(Pacer::new);
    let raised = || stop.flag.is_some_and(|f| f.load(Ordering::Acquire));
    let ended = loop {
        if raised() {
            break Ended::Stopped;
        }
        if stop.max_ticks.is_some_and(|m| ticks >= m)
            || stop
                .max_wall_s
                .is_some_and(|d| started.elapsed().as_secs_f64() >= d)
        {
            break Ended::Limit;
        }
        if let Some(p) = &mut pacer {
            let mut due_s = (app.world().resource::<TickClock>().tick + 1) as f64 * TICK_PERIOD_S;
            if let Some(paced) = stop.paced_time {
                due_s = paced(app, due_s);
            }
            if !p.wait_for(due_s, raised) {
                break Ended::Stopped;
            }
        }
        let tick_start = Instant::now();
        {
            let mut c = app.world_mut().resource_mut::<TickClock>();
            c.tick += 1;
            c.time_s = match clock {
                Clock::Stepped => c.tick as f64 * TICK_PERIOD_S,
                Clock::Wall => started.elapsed().as_secs_f64(),
            };
        }
        app.world_mut().run_schedule(Tick);
        ticks += 1;
        let took = tick_start.elapsed();
        longest = longest.max(took.as_secs_f64());
        if took > period {
            overruns += 1;
        }
        let info = TickInfo {
            ticks,
            took_s: took.as_secs_f64(),
            overruns,
        };
        if observer(app, &info).is_break() {
            break Ended::Stopped;
        }
        if stop.source_finished && app.world().resource::<SensorInbox>().finished {
            break Ended::SourceFinished;
        }
        if stop.task_done && task_finished(app) {
            let left = settle.get_or_insert(SETTLE_TICKS);
            if *left == 0 {
                break Ended::TaskDone;
            }
            *left -= 1;
        }
        if clock == Clock::Wall {
            let now = Instant::now();
            if next > now {
                std::thread::sleep(next - now);
                next += period;
            } else {
                next = now + period;
            }
        }
    };
    LoopReport {
        ticks,
        wall_time_s: started.elapsed().as_secs_f64(),
        sim_time_s: app.world().resource::<TickClock>().time_s,
        overruns,
        longest_tick_s: longest,
        ended,
    }
}

/// A progress bar over `total` ticks labelled `label`, or none when `show` is false.
pub fn progress_bar(show: bool, label: &str, total: u64) -> Option<indicatif::ProgressBar> {
    show.then(|| {
        let b = indicatif::ProgressBar::new(total);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{prefix} [{bar:40}] {pos}/{len} ticks ({elapsed}, ETA {eta})",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        b.set_prefix(label.to_string());
        b
    })
}

/// Ends a progress bar at 100 %: a run that ends early (its task done, its log used
/// up) shows the ticks it took as the whole.
pub fn finish_bar(bar: Option<indicatif::ProgressBar>, ticks: u64) {
    if let Some(b) = bar {
        b.set_length(ticks);
        b.set_position(ticks);
        b.finish();
    }
}

//! Each command: its arguments mapped to a driver's setup or options, the driver run,
//! the summary printed. Returns the process's exit code ([`exit`]).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result};

use super::args::{LiveArgs, ModeArg, Models, ReplayArgs, RobotArgs, RobotTaskArg};
use super::live::live_hooks;
use super::signals;
use super::summary::{print_metrics, print_robot};
use crate::config::{StackConfig, StackOverrides};
use crate::core::Mode;
use crate::localization::sensor_model::SensorModelConfig;
use crate::mapping::map_io::read_any_map;
use crate::output::report::{Metrics, RunFacts, Source, collect_metrics, write_metrics};
use crate::replay::open::{LogOptions, open_log};
use crate::replay::stream::ScanTiming;
use crate::replay::synthetic_odometry::SyntheticOdometryConfig;
use crate::run::replay::{ReplayOptions, replay_with};
use crate::run::scenario::Scenario;
use crate::run::sim::{RunOptions, run_scenario_with};
use crate::view::status::SourceKind;

/// The exit codes of `botlab` (README, Commands).
pub mod exit {
    /// Success.
    pub const SUCCESS: u8 = 0;
    /// An error: bad input, unreadable files, a failed write (printed as `error: ...`).
    pub const ERROR: u8 = 1;
    /// `plan`: there is no path (the reason is printed).
    pub const NO_PATH: u8 = 2;
    /// `run`: the mission failed (waypoints not all reached), the robot collided, or the
    /// exploration did not complete.
    pub const TASK_FAILED: u8 = 3;
    /// `run`, `replay`: stopped by Ctrl-C or SIGTERM; the outputs so far were written,
    /// marked `"partial": true` in `metrics.json`.
    pub const INTERRUPTED: u8 = 130;
}

/// Installs the Ctrl-C / SIGTERM handler of `run` and `replay` and returns its flag: the
/// first signal raises it (the tick loop ends after the tick in progress and the outputs
/// are written), one more than [`signals::SAME_STOP_S`] later exits at once with
/// [`exit::INTERRUPTED`].
fn stop_on_signal() -> Result<&'static AtomicBool> {
    signals::stop_flag(exit::INTERRUPTED)
}

/// The exit code of a finished `run` or `replay`.
fn exit_code(m: &Metrics) -> ExitCode {
    if m.partial {
        ExitCode::from(exit::INTERRUPTED)
    } else if m.task_failed() {
        eprintln!(
            "task failed: {:?} ({}/{} waypoints), {} collisions, exploration {:?}",
            m.mission_status,
            m.waypoints_reached,
            m.waypoints_total,
            m.collisions.unwrap_or(0),
            m.exploration_state
        );
        ExitCode::from(exit::TASK_FAILED)
    } else {
        ExitCode::SUCCESS
    }
}

/// Sets the worker threads of the data-parallel stages (default: all cores).
pub fn set_threads(threads: Option<usize>) -> Result<()> {
    if let Some(n) = threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build_global()
            .context("setting up the thread pool")?;
    }
    Ok(())
}

impl Models {
    /// True for the report's model set.
    pub fn report(self) -> bool {
        self == Models::Report
    }
}

impl From<ModeArg> for Mode {
    fn from(m: ModeArg) -> Self {
        match m {
            ModeArg::Slam => Mode::Slam,
            ModeArg::Localization => Mode::Localization,
            ModeArg::Mapping => Mode::Mapping,
        }
    }
}

/// `botlab run`: a scenario (default: the embedded one) in simulation.
pub fn run(
    scenario: Option<PathBuf>,
    opts: RunOptions,
    threads: Option<usize>,
    live: LiveArgs,
) -> Result<ExitCode> {
    set_threads(threads)?;
    let scenario = match scenario {
        Some(p) => Scenario::load(&p)?,
        None => Scenario::default_scenario(),
    };
    let out = opts
        .out_dir
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&scenario.name));
    let stop = stop_on_signal()?;
    let mut hooks = live_hooks(&live, SourceKind::Sim, &out)?;
    let m = run_scenario_with(
        &scenario,
        &RunOptions {
            out_dir: Some(out.clone()),
            ..opts
        },
        Some(stop),
        &mut hooks,
    )?;
    print_metrics(&m);
    println!("outputs in {}", out.display());
    Ok(exit_code(&m))
}

/// `botlab replay`: a log through the stack.
pub fn replay_log(args: ReplayArgs) -> Result<ExitCode> {
    set_threads(args.threads)?;
    let log = open_log(
        &args.log,
        &LogOptions {
            poses_channel: args.poses.clone(),
            timing: ScanTiming {
                time_offset_s: args.lidar_offset,
                spread_period_s: args.scan_period,
            },
            synthetic_odometry: args.synthetic_odometry,
            reference_offset_s: args.reference_offset,
        },
    )?;
    for w in log.stream.damage.iter().chain(&log.warnings) {
        eprintln!("warning: {w}");
    }
    if !args.quiet {
        eprintln!("{}", log.counts.summary());
    }
    let chosen = args.stack.is_some() || log.stack.is_some() || args.map.is_some();
    let mut base = match &args.stack {
        Some(p) => StackConfig::load(p)?,
        None => log.stack.clone().unwrap_or_default(),
    };
    // The defaults' 10 m map is the course arena's: a larger log grows it (a stack
    // file, a recording's own configuration or a given map is used as it is).
    if !chosen && let Some((map, why)) = log.fit_map(&base.map) {
        eprintln!("note: {why}");
        base.map = map;
    }
    // Scans seconds apart: a wall ahead is seen by one scan before the next must match
    // it, so every mapped cell counts (the default waits for a second hit).
    if !chosen
        && let Some(dt) = log.median_scan_interval_s()
        && dt > crate::replay::open::SPARSE_SCAN_S
        && let SensorModelConfig::LikelihoodField(c) = &mut base.filter.sensor_model
        && c.occupied_threshold > 0
    {
        c.occupied_threshold = 0;
        eprintln!(
            "note: scans {dt:.1} s apart: every mapped cell is a wall for the likelihood field (occupied_threshold 0; --stack FILE sets it)"
        );
    }
    // Odometry botlab made itself has a known noise: the action model matches it.
    if !chosen && args.synthetic_odometry.is_some() {
        let made = SyntheticOdometryConfig::default();
        base.filter.action_model = made.matching_action_model(base.filter.action_model);
        eprintln!(
            "note: action model matched to the synthetic odometry's noise ({}x its std; --stack FILE sets it)",
            crate::replay::synthetic_odometry::ACTION_NOISE_MARGIN
        );
    }
    let stack = StackOverrides {
        report_models: args.models.report(),
        mode: Some(args.mode.into()),
        particles: args.particles,
    }
    .apply(base);
    stack.validate().map_err(anyhow::Error::msg)?;
    let map = match &args.map {
        Some(p) => Some(read_any_map(p).map_err(anyhow::Error::msg)?),
        None if args.mode == ModeArg::Localization => {
            anyhow::bail!("--mode localization needs --map FILE")
        }
        None => None,
    };
    let stem = args
        .log
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("replay")
        .to_string();
    let out_dir = args.out.unwrap_or_else(|| PathBuf::from("out").join(stem));
    let opts = ReplayOptions {
        stack,
        map,
        seed: args.seed.or(log.seed).unwrap_or(1),
        out_dir: out_dir.clone(),
        progress: !args.quiet,
        start: log.start,
    };
    let stop = stop_on_signal()?;
    let mut hooks = live_hooks(&args.live, SourceKind::Replay, &out_dir)?;
    let m = replay_with(&args.log, log, &opts, Some(stop), &mut hooks)?;
    print_metrics(&m);
    println!("outputs in {}", out_dir.display());
    Ok(exit_code(&m))
}

/// `botlab robot`: the real MBot until the task is done or a stop signal.
pub fn robot(args: RobotArgs) -> Result<ExitCode> {
    use crate::hardware::config::HardwareConfig;
    use crate::hardware::ports::Shared;
    use crate::run::robot::{RobotOptions, RobotTask, run_robot_with};
    let cfg = HardwareConfig::load(&args.config)?;
    let out = args.out.unwrap_or_else(|| PathBuf::from("out/robot"));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let log = args.log.unwrap_or_else(|| out.join("robot.log"));
    let map = args
        .map
        .as_deref()
        .map(read_any_map)
        .transpose()
        .map_err(anyhow::Error::msg)?;
    let shared = Shared::default();
    // Ctrl-C and SIGTERM only raise the stop flag: the run loop and the serial threads
    // then stop the robot, close the log, and the program exits normally.
    let safety = shared.safety.clone();
    let signalled = std::sync::Arc::new(AtomicBool::new(false));
    let raised = signalled.clone();
    // A signal more than half a second later: the user wants out now (the board still
    // stops its motors 1 s after the last timesync).
    signals::install(exit::INTERRUPTED, move || {
        raised.store(true, Ordering::Release);
        safety.stop.store(true, Ordering::Release);
        "stopping the robot"
    })?;
    let opts = RobotOptions {
        task: match args.task {
            RobotTaskArg::Explore => RobotTask::Explore,
            RobotTaskArg::Looper => RobotTask::Looper,
            RobotTaskArg::Localize => RobotTask::Localize,
        },
        map,
        log: log.clone(),
        max_duration_s: args.duration,
        over_lcm: args.over_lcm.map(|url| (url, args.live.lcm_profile)),
    };
    crate::output::files::clear_outputs(&out)?;
    let mut hooks = live_hooks(&args.live, SourceKind::Robot, &out)?;
    let (app, report) = run_robot_with(&cfg, &opts, shared, &mut hooks)?;
    crate::output::files::write_outputs(&app, &out)
        .with_context(|| format!("writing outputs to {}", out.display()))?;
    let facts = RunFacts {
        start: cfg.start,
        robot_radius_m: cfg.stack.planning.robot_radius_m,
        sim_time_s: report.wall_time_s,
        wall_time_s: report.wall_time_s,
        overruns: Some(report.overruns),
        longest_tick_ms: report.longest_tick_s * 1e3,
        // A stop signal is how a robot run usually ends (exit 0): its outputs are
        // marked partial all the same.
        partial: signalled.load(Ordering::Acquire),
        ..RunFacts::stepped(
            args.config.display().to_string(),
            Source::Robot,
            cfg.seed,
            *app.world().resource::<Mode>(),
            report.ticks,
        )
    };
    write_metrics(&collect_metrics(&app, &facts), &out)?;
    print_robot(&report, &log);
    println!("outputs in {}", out.display());
    Ok(ExitCode::SUCCESS)
}

/// `botlab relations`: the Kümmerle et al. metric of a TUM trajectory.
pub fn relations(trajectory: &Path, relations: &Path, time_offset: f64) -> Result<ExitCode> {
    use crate::eval::relations::{MATCH_TOLERANCE_S, read_relations, score_relations};
    let track = crate::output::tum::read_tum(trajectory).map_err(anyhow::Error::msg)?;
    let rel = read_relations(relations)?;
    let score = score_relations(&rel, &track, time_offset, MATCH_TOLERANCE_S);
    if score.count == 0 {
        // A mean over nothing is no score: say why none matched.
        let span = |ts: &mut dyn Iterator<Item = f64>| {
            ts.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), t| {
                (a.min(t), b.max(t))
            })
        };
        let (t0, t1) = span(&mut track.iter().map(|p| p.t + time_offset));
        let (r0, r1) = span(&mut rel.iter().flat_map(|r| [r.t1, r.t2]));
        anyhow::bail!(
            "{}: no relation of {} matched the trajectory: its {} poses span {t0:.3}-{t1:.3} s after --time-offset {time_offset}, the {} relations {r0:.3}-{r1:.3} s (within {MATCH_TOLERANCE_S} s of a pose at both ends; the Intel lab's relations need --time-offset 976052857.337 on its slam.tum)",
            trajectory.display(),
            relations.display(),
            track.len(),
            rel.len()
        );
    }
    println!(
        "{}: {score} (against {}, poses matched within {MATCH_TOLERANCE_S} s)",
        trajectory.display(),
        relations.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// `botlab plan`: exit 0 with the path, 2 with the reason there is none.
pub fn plan(
    map: &Path,
    from: (f64, f64),
    to: (f64, f64),
    radius: f64,
    no_wall_cost: bool,
) -> Result<ExitCode> {
    use crate::planning::astar::{AstarConfig, plan};
    use crate::planning::obstacle_distance::ObstacleDistanceGrid;
    use crate::planning::simplify::simplify;
    let grid = read_any_map(map).map_err(anyhow::Error::msg)?;
    let mut cfg = AstarConfig {
        robot_radius_m: radius,
        ..Default::default()
    };
    if no_wall_cost {
        cfg.wall_cost = None;
    }
    cfg.validate()
        .map_err(anyhow::Error::msg)
        .context("--radius")?;
    let distances = ObstacleDistanceGrid::new(&grid);
    match plan(&distances, from, to, &cfg) {
        Ok(path) => {
            // To the millimetre: the grid's cells are centimetres, and binary fractions
            // such as 0.9750000000000002 say nothing more.
            for (x, y) in simplify(&distances, radius, &path) {
                println!("{x:.3} {y:.3}");
            }
            Ok(ExitCode::SUCCESS)
        }
        Err(e) => {
            println!("{e}");
            Ok(ExitCode::from(exit::NO_PATH))
        }
    }
}

/// `botlab astar-test`: the course suite, printed like the course's test.
pub fn astar_test(dir: &Path, repeats: usize) -> Result<ExitCode> {
    use crate::eval::course_suite::{SuiteOptions, run_suite_with};
    let report = run_suite_with(
        dir,
        &SuiteOptions {
            repeats: repeats.max(1),
            ..Default::default()
        },
    )?;
    print!("{report}");
    Ok(if report.passed() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// `botlab config`: the default stack, commented (`assets/stacks/default.ron`, checked
/// against the defaults by a test) or plain.
pub fn config(plain: bool) -> Result<ExitCode> {
    if plain {
        print!("{}", crate::config::default_stack_plain());
    } else {
        print!("{}", crate::config::DEFAULT_STACK_RON);
    }
    Ok(ExitCode::SUCCESS)
}

/// `botlab view DIR`: a finished run's outputs in the cockpit, served until Ctrl-C.
pub fn view_dir(dir: &Path, addr: std::net::SocketAddr) -> Result<ExitCode> {
    let state = crate::view::recorded::load_recorded(dir)?;
    let server = crate::view::start_recorded(addr, state)?;
    println!(
        "view of {}: {} (Ctrl-C to stop)",
        dir.display(),
        server.url()
    );
    loop {
        std::thread::park();
    }
}

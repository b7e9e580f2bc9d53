//! The `botlab` command line: run scenarios (and, as the stack grows, replay logs,
//! plan, benchmark and drive the robot).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};

use botlab::run::{RunOptions, run_scenario};
use botlab::scenario::Scenario;

/// botlab: mapping, particle-filter SLAM, planning, exploration and control for the MBot.
#[derive(Parser, Debug)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

/// Which model set the particle filter uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
enum Models {
    /// The scenario's models (the stack's defaults unless it says otherwise).
    #[default]
    Scenario,
    /// The report's models (Table II noise, Algorithm 2 scores).
    Report,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Runs a scenario in simulation and writes its outputs.
    Run {
        /// Scenario file (default: the embedded scenarios/dungeon_explorer.ron).
        scenario: Option<PathBuf>,
        /// Output directory (default out/<scenario name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replaces the scenario's seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Replaces the particle count.
        #[arg(long)]
        particles: Option<usize>,
        /// Worker threads for the data-parallel stages (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Model set.
        #[arg(long, value_enum, default_value_t)]
        models: Models,
        /// Also write the run's sensor stream to this RON recording (replay it with
        /// `botlab replay FILE.ron`).
        #[arg(long)]
        record: Option<PathBuf>,
        /// Do not tell the stack the start pose: global localization (the scenario
        /// must be in localization mode).
        #[arg(long)]
        unknown_start: bool,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Plans a path on a course .map file and prints it, one `x y` per line (metres),
    /// start first and goal last; exits 2 when there is none, printing why.
    Plan {
        /// The map (course .map format).
        map: PathBuf,
        /// Start, `X,Y` in metres.
        #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
        from: (f64, f64),
        /// Goal, `X,Y` in metres.
        #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
        to: (f64, f64),
        /// Robot radius in metres (cells closer to an obstacle are refused).
        #[arg(long, default_value_t = 0.1)]
        radius: f64,
        /// Shortest path only: no cost for passing close to walls.
        #[arg(long)]
        no_wall_cost: bool,
    },
    /// Replays a recorded log (course LCM, CARMEN, or a RON recording) through the stack
    /// and scores it against its reference poses.
    Replay(ReplayArgs),
    /// Benchmarks: `particles` sweeps the particle count of one SLAM step on the
    /// drive-square log and prints the most that run at 10 Hz.
    Bench {
        /// What to benchmark (`particles`).
        what: BenchKind,
        /// The workload log.
        #[arg(
            long,
            default_value = "../shared/data/botlab/logs/drive_square_10mx10m_5cm.log"
        )]
        log: PathBuf,
        /// A short run (under a minute).
        #[arg(long)]
        quick: bool,
    },
    /// Drives the real MBot: the control board and the RPLidar over serial, the stack at
    /// 10 Hz on the wall clock, every received message recorded to an LCM log (replay
    /// it with `botlab replay LOG`). Ctrl-C or SIGTERM stops the robot, then exits.
    Robot(RobotArgs),
    /// Scores a TUM trajectory with the Kümmerle et al. relations metric.
    Relations {
        /// The trajectory (TUM rows).
        trajectory: PathBuf,
        /// The relations file (`t1 t2 dx dy dz droll dpitch dyaw`).
        relations: PathBuf,
        /// Seconds added to the trajectory's times to match the relations'.
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        time_offset: f64,
    },
    /// Runs the course's A* test suite found in DIR (empty, filled, narrow, wide, convex
    /// with convex_poses_fixed.txt, maze); exits non-zero unless every map passes.
    AstarTest {
        /// The folder of the suite's .map and _poses.txt files.
        dir: PathBuf,
        /// Times each query this many times (the timings are per call).
        #[arg(long, default_value_t = 1)]
        repeats: usize,
    },
}

/// Benchmarks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum BenchKind {
    /// Particles at 10 Hz.
    Particles,
}

/// The stack's mode, on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum ModeArg {
    /// Localize on the map being built, then update it.
    Slam,
    /// Localize on `--map`, which is never changed.
    Localization,
    /// Build a map from the `--poses` channel.
    Mapping,
}

/// `botlab replay`.
fn replay(args: ReplayArgs) -> Result<ExitCode> {
    use botlab::replay::stream::{ScanTiming, SensorStream};
    use botlab::run_replay::{ReplayOptions, replay};
    set_threads(args.threads)?;
    let timing = ScanTiming {
        time_offset_s: args.lidar_offset,
        spread_period_s: args.scan_period,
    };
    let seed = args.seed.unwrap_or(1);
    let (stream, start, seed, recorded_stack) = match log_format(&args.log)? {
        LogFormat::Recording => {
            let rec = botlab::replay::recording::read_recording(&args.log)?;
            (
                rec.to_sensor_stream(),
                Some(rec.start),
                args.seed.unwrap_or(rec.seed),
                rec.stack,
            )
        }
        LogFormat::Lcm => (
            SensorStream::from_lcm(&args.log, &args.poses, &timing)?,
            None,
            seed,
            None,
        ),
        LogFormat::Carmen => (
            carmen_stream(&args.log, args.synthetic_odometry)?,
            None,
            seed,
            None,
        ),
    };
    let mut stream = stream;
    if args.reference_offset != 0.0 {
        stream
            .truth
            .iter_mut()
            .for_each(|p| p.t += args.reference_offset);
    }
    for d in &stream.damage {
        eprintln!("warning: {d}");
    }
    let mut stack = match &args.stack {
        Some(p) => botlab::config::StackConfig::load(p)?,
        None => recorded_stack.unwrap_or_default(),
    };
    if args.models == Models::Report {
        stack.filter = botlab::config::FilterConfig {
            particles: stack.filter.particles,
            ..botlab::config::FilterConfig::report()
        };
    }
    stack.mode = match args.mode {
        ModeArg::Slam => botlab::app::Mode::Slam,
        ModeArg::Localization => botlab::app::Mode::Localization,
        ModeArg::Mapping => botlab::app::Mode::Mapping,
    };
    if let Some(n) = args.particles {
        stack.filter.particles = n;
    }
    stack.validate().map_err(anyhow::Error::msg)?;
    let map = match &args.map {
        Some(p) => Some(botlab::mapping::map_file::read_map(p)?),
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
        seed,
        out_dir: out_dir.clone(),
        progress: !args.quiet,
        start,
    };
    let m = replay(&args.log, stream, &opts)?;
    println!(
        "{}: {:?}, {} scans in {:.1} s of log, replayed in {:.2} s ({} skipped, {} short)",
        m.log, m.mode, m.scans, m.sim_time_s, m.wall_time_s, m.scans_skipped, m.short_scans
    );
    if let (Some(mean), Some(max), Some(om), Some(ox)) = (
        m.pose_error_mean_m,
        m.pose_error_max_m,
        m.odometry_error_mean_m,
        m.odometry_error_max_m,
    ) {
        println!(
            "pose error against TRUE_POSE: mean {mean:.4} m, max {max:.4} m; odometry: mean {om:.4} m, max {ox:.4} m"
        );
    }
    if let Some(r) = &m.retimed_reference {
        println!(
            "against TRUE_POSE re-timed to its even rate: mean {:.4} m, max {:.4} m; odometry: mean {:.4} m, max {:.4} m",
            r.pose_error_mean_m,
            r.pose_error_max_m,
            r.odometry_error_mean_m,
            r.odometry_error_max_m
        );
    }
    println!("outputs in {}", out_dir.display());
    Ok(ExitCode::SUCCESS)
}

/// `--scan-period`: seconds, or `auto`.
fn parse_scan_period(s: &str) -> Result<f64, String> {
    if s == "auto" {
        return Ok(botlab::replay::stream::ScanTiming::AUTO);
    }
    match s.parse::<f64>() {
        Ok(p) if p >= 0.0 => Ok(p),
        _ => Err(format!("`{s}` is not a period in seconds >= 0 nor `auto`")),
    }
}

/// The kinds of log `botlab replay` reads.
enum LogFormat {
    /// A course LCM event log (starts with the LCM sync word).
    Lcm,
    /// A RON recording of `botlab run --record` (`.ron`).
    Recording,
    /// A CARMEN text log.
    Carmen,
}

/// Tells the format by the extension (`.ron`) or the first bytes (LCM's sync word).
fn log_format(path: &std::path::Path) -> Result<LogFormat> {
    use std::io::Read;
    if path.extension().is_some_and(|e| e == "ron") {
        return Ok(LogFormat::Recording);
    }
    let mut head = [0u8; 4];
    let mut f = std::fs::File::open(path).with_context(|| format!("{}", path.display()))?;
    let n = f
        .read(&mut head)
        .with_context(|| format!("{}", path.display()))?;
    Ok(if n == 4 && head == botlab::replay::lcm_log::SYNC_BYTES {
        LogFormat::Lcm
    } else {
        LogFormat::Carmen
    })
}

/// A CARMEN log as a stream: its laser poses are the reference; the odometry is its
/// ODOM lines, or, with `synthetic`, the laser poses plus seeded drift.
fn carmen_stream(
    path: &std::path::Path,
    synthetic: Option<u64>,
) -> Result<botlab::replay::stream::SensorStream> {
    use botlab::replay::carmen_stream::{carmen_stream, sorted_laser_poses};
    use botlab::replay::synthetic_odometry::{SyntheticOdometryConfig, synthesize_odometry};
    let log = botlab::replay::carmen::read_carmen(path)?;
    let odometry = synthetic.map(|seed| {
        synthesize_odometry(
            &sorted_laser_poses(&log),
            &SyntheticOdometryConfig::default(),
            seed,
        )
    });
    Ok(carmen_stream(&log, odometry.as_deref()).into_sensor_stream())
}

/// `botlab relations`: the Kümmerle et al. metric of a TUM trajectory.
fn relations(
    trajectory: &std::path::Path,
    relations: &std::path::Path,
    time_offset: f64,
) -> Result<ExitCode> {
    use botlab::replay::relations::{MATCH_TOLERANCE_S, read_relations, score_relations};
    let track = botlab::output::tum::read_tum(trajectory).map_err(anyhow::Error::msg)?;
    let rel = read_relations(relations)?;
    let score = score_relations(&rel, &track, time_offset, MATCH_TOLERANCE_S);
    println!("{}: {score}", trajectory.display());
    Ok(ExitCode::SUCCESS)
}

/// Arguments of `botlab replay`.
#[derive(clap::Args, Debug)]
struct ReplayArgs {
    /// The log: a course LCM event log, or a RON recording (`.ron`) of `botlab run --record`.
    log: PathBuf,
    /// Mode.
    #[arg(long, value_enum, default_value = "slam")]
    mode: ModeArg,
    /// A course .map to localize on (localization) or to continue (slam).
    #[arg(long)]
    map: Option<PathBuf>,
    /// Channel of known poses for mapping mode.
    #[arg(long, default_value = "TRUE_POSE")]
    poses: String,
    /// Particle count.
    #[arg(long)]
    particles: Option<usize>,
    /// Seed (default: the recording's, or 1).
    #[arg(long)]
    seed: Option<u64>,
    /// Output directory (default out/<log name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Seconds added to every scan's stamp (the lidar's clock against the odometry's).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    lidar_offset: f64,
    /// Seconds added to the reference poses' (TRUE_POSE) stamps before scoring: the
    /// motion capture's latency against the odometry's clock.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    reference_offset: f64,

    /// CARMEN logs: replace the odometry by the laser poses plus seeded drift (5 % of
    /// translation, 5 % of rotation, 2 deg per metre), for logs whose poses are corrected.
    #[arg(long)]
    synthetic_odometry: Option<u64>,
    /// Spread single-stamp scans over this period, s, the turn ending at its stamp
    /// (`auto`: the median interval between scans; 0: keep the stamps).
    #[arg(long, default_value = "0", value_parser = parse_scan_period)]
    scan_period: f64,
    /// Model set.
    #[arg(long, value_enum, default_value_t)]
    models: Models,
    /// The stack's parameters, a RON file of the `stack:` part of a scenario (the mode
    /// and particle flags still apply over it).
    #[arg(long)]
    stack: Option<PathBuf>,
    /// Worker threads.
    #[arg(long)]
    threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// The task of `botlab robot`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum RobotTaskArg {
    /// Frontier exploration with SLAM, then back to the start.
    Explore,
    /// The config's Looper laps (SLAM; localization on `--map` if given).
    Looper,
    /// Localize on `--map` and stay put until stopped.
    Localize,
}

/// Arguments of `botlab robot`.
#[derive(clap::Args, Debug)]
struct RobotArgs {
    /// The robot config (RON; see assets/robot/mbot_classic.ron).
    config: PathBuf,
    /// What to do.
    #[arg(long, value_enum, default_value = "looper")]
    task: RobotTaskArg,
    /// A course .map to localize on.
    #[arg(long)]
    map: Option<PathBuf>,
    /// The LCM log of everything received (default out/robot/robot.log).
    #[arg(long)]
    log: Option<PathBuf>,
    /// Output directory for the trajectories and map (default out/robot).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Stop after this many seconds.
    #[arg(long)]
    duration: Option<f64>,
}

/// `botlab robot`.
fn robot(args: RobotArgs) -> Result<ExitCode> {
    use botlab::hardware::config::HardwareConfig;
    use botlab::hardware::ports::Shared;
    use botlab::run_robot::{RobotOptions, RobotTask, run_robot};
    let cfg = HardwareConfig::load(&args.config)?;
    let out = args.out.unwrap_or_else(|| PathBuf::from("out/robot"));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let log = args.log.unwrap_or_else(|| out.join("robot.log"));
    let map = args
        .map
        .as_deref()
        .map(botlab::mapping::map_file::read_map)
        .transpose()?;
    let shared = Shared::default();
    // Ctrl-C and SIGTERM only raise the stop flag: the run loop and the serial threads
    // then stop the robot, close the log, and the program exits normally.
    let safety = shared.safety.clone();
    ctrlc::set_handler(move || {
        if safety.stopping() {
            // A second signal: the user wants out now (the board still stops its
            // motors 1 s after the last timesync).
            eprintln!("second stop signal: exiting at once");
            std::process::exit(130);
        }
        eprintln!("stopping the robot");
        safety
            .stop
            .store(true, std::sync::atomic::Ordering::Release);
    })
    .context("installing the Ctrl-C / SIGTERM handler")?;
    let opts = RobotOptions {
        task: match args.task {
            RobotTaskArg::Explore => RobotTask::Explore,
            RobotTaskArg::Looper => RobotTask::Looper,
            RobotTaskArg::Localize => RobotTask::Localize,
        },
        map,
        log: log.clone(),
        max_duration_s: args.duration,
    };
    let (app, report) = run_robot(&cfg, &opts, shared)?;
    botlab::run::write_outputs(&app, &out)
        .with_context(|| format!("writing outputs to {}", out.display()))?;
    let c = &report.counters;
    println!(
        "{} ticks in {:.1} s ({} overran, longest {:.0} ms); task {:?}",
        report.ticks,
        report.wall_time_s,
        report.overruns,
        report.longest_tick_s * 1e3,
        report.mission_status
    );
    println!(
        "board: {} packets, {} bad headers, {} bad checksums, {} bad messages; {} timesyncs and {} commands sent; watchdog held the robot {} times",
        c.board_frames,
        c.board_bad_headers,
        c.board_bad_checksums,
        c.board_bad_messages,
        c.timesyncs_sent,
        c.commands_sent,
        c.holds
    );
    println!(
        "lidar: {} samples, {} failed the check bits, {} implausible; {} turns ({} dropped), {} restarts",
        c.lidar_samples,
        c.lidar_bad_samples,
        c.lidar_implausible_samples,
        c.scans,
        c.dropped_turns,
        c.lidar_restarts
    );
    let events: u64 = report.record.counts.values().sum();
    println!("recorded {events} messages to {}", log.display());
    if let Some(e) = &report.record.error {
        eprintln!("warning: recording stopped: {e}");
    }
    println!("outputs in {}", out.display());
    Ok(ExitCode::SUCCESS)
}

/// Parses `X,Y`.
fn parse_point(s: &str) -> Result<(f64, f64), String> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| format!("`{s}`: expected X,Y"))?;
    let p = |v: &str| v.trim().parse::<f64>().map_err(|e| format!("`{v}`: {e}"));
    Ok((p(x)?, p(y)?))
}

/// `botlab plan`: exit 0 with the path, 2 with the reason there is none.
fn plan(
    map: &std::path::Path,
    from: (f64, f64),
    to: (f64, f64),
    radius: f64,
    no_wall_cost: bool,
) -> Result<ExitCode> {
    use botlab::planning::astar::{AstarConfig, plan};
    use botlab::planning::obstacle_distance::ObstacleDistanceGrid;
    use botlab::planning::simplify::simplify;
    let grid = botlab::mapping::map_file::read_map(map)?;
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
            for (x, y) in simplify(&distances, radius, &path) {
                println!("{x} {y}");
            }
            Ok(ExitCode::SUCCESS)
        }
        Err(e) => {
            println!("{e}");
            Ok(ExitCode::from(2))
        }
    }
}

/// `botlab astar-test`: the course suite, printed like the course's test.
fn astar_test(dir: &std::path::Path, repeats: usize) -> Result<ExitCode> {
    use botlab::planning::course_suite::{SuiteOptions, run_suite_with};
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

fn set_threads(threads: Option<usize>) -> Result<()> {
    if let Some(n) = threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build_global()
            .context("setting up the thread pool")?;
    }
    Ok(())
}

fn run(scenario: Option<PathBuf>, opts: RunOptions, threads: Option<usize>) -> Result<()> {
    set_threads(threads)?;
    let scenario = match scenario {
        Some(p) => Scenario::load(&p)?,
        None => Scenario::default_scenario(),
    };
    let out = opts
        .out_dir
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&scenario.name));
    let m = run_scenario(
        &scenario,
        &RunOptions {
            out_dir: Some(out.clone()),
            ..opts
        },
    )?;
    println!(
        "{}: {} steps ({:.1} s simulated) in {:.2} s; task {:?} ({}/{} waypoints), {} collisions",
        m.scenario,
        m.steps,
        m.sim_time_s,
        m.wall_time_s,
        m.mission_status,
        m.waypoints_reached,
        m.waypoints_total,
        m.collisions
    );
    println!(
        "pose error: mean {:.4} m, max {:.4} m, std {:.4} m, heading {:.2} deg; odometry: mean {:.4} m, max {:.4} m",
        m.pose_error_mean_m,
        m.pose_error_max_m,
        m.pose_error_std_m,
        m.heading_error_mean_deg,
        m.odometry_error_mean_m,
        m.odometry_error_max_m
    );
    let l = &m.localization;
    println!(
        "localization: converged at {:?} s, lost at {:?} s, {} particles injected, particles {}..{}, fit mean {:.3}",
        l.converged_at_s,
        l.lost_at_s,
        l.injected_particles,
        l.particles_min,
        l.particles_max,
        l.fit_mean
    );
    if let (Some(state), Some(explored), Some(home)) =
        (m.exploration_state, m.explored_fraction, m.home_error_m)
    {
        println!(
            "exploration: {state:?}, explored {:.1} % of the reachable area, home error {home:.4} m",
            100.0 * explored
        );
    }
    println!("outputs in {}", out.display());
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        None => run(
            None,
            RunOptions {
                progress: true,
                ..Default::default()
            },
            None,
        )
        .map(|()| ExitCode::SUCCESS),
        Some(Command::Run {
            scenario,
            out,
            seed,
            particles,
            threads,
            models,
            record,
            unknown_start,
            quiet,
        }) => run(
            scenario,
            RunOptions {
                out_dir: out,
                seed,
                particles,
                report_models: models == Models::Report,
                progress: !quiet,
                record,
                unknown_start,
            },
            threads,
        )
        .map(|()| ExitCode::SUCCESS),
        Some(Command::Plan {
            map,
            from,
            to,
            radius,
            no_wall_cost,
        }) => plan(&map, from, to, radius, no_wall_cost),
        Some(Command::AstarTest { dir, repeats }) => astar_test(&dir, repeats),
        Some(Command::Replay(args)) => replay(args),
        Some(Command::Robot(args)) => robot(args),
        Some(Command::Bench {
            what: BenchKind::Particles,
            log,
            quick,
        }) => botlab::bench::bench_particles(&log, quick).map(|()| ExitCode::SUCCESS),
        Some(Command::Relations {
            trajectory,
            relations: rel,
            time_offset,
        }) => relations(&trajectory, &rel, time_offset),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

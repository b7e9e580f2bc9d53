//! The command line's arguments (clap). `main.rs` parses them and hands them to
//! [`super::commands`].

use std::path::PathBuf;

use clap::{Parser, Subcommand, ValueEnum};

use crate::eval::explore_suite::{Shard, SuiteKind};
use crate::lcm::udpm::UdpmUrl;
use crate::run::hooks::Speed;

/// botlab: mapping, particle-filter SLAM, planning, exploration and control for the MBot.
#[derive(Parser, Debug)]
#[command(version = concat!(env!("CARGO_PKG_VERSION"), " (commit ", env!("BOTLAB_COMMIT"), ")"), about)]
pub struct Cli {
    #[command(subcommand)]
    /// The subcommand (default: `run` on the embedded scenario).
    pub command: Option<Command>,
}

/// Which model set the particle filter uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum Models {
    /// The scenario's models (the stack's defaults unless it says otherwise).
    #[default]
    Scenario,
    /// The report's models (Table II noise, Algorithm 2 scores).
    Report,
}

/// The subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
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
        #[arg(long, value_parser = at_least_one)]
        particles: Option<usize>,
        /// Worker threads for the data-parallel stages (default: all cores).
        #[arg(long, value_parser = at_least_one)]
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
        /// Watching and pacing the run.
        #[command(flatten)]
        live: LiveArgs,
    },
    /// Generates worlds (`sim::arena_gen`: mazes, buildings), runs the Dungeon Explorer
    /// on each (the embedded scenario, or --scenario FILE, with only the world and start
    /// changed) and prints one row per world and a summary; exits 3 when a target of
    /// issue 12 is missed. `--shard K/N` runs a slice of the suite; `--merge DIR...`
    /// prints the table of the slices' output folders.
    ExploreSuite {
        /// Worlds to run (in the whole suite, all shards).
        #[arg(long, default_value_t = 50, value_parser = at_least_one)]
        worlds: usize,
        /// Seed of the first world; world k has seed SEED + k.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Runs at once (default: the cores available).
        #[arg(long, value_parser = at_least_one)]
        jobs: Option<usize>,
        /// Which worlds: mixed makes the even seeds mazes and the odd ones buildings.
        #[arg(long, value_enum, default_value_t)]
        kind: SuiteKind,
        /// Size of each world, m (a maze's side, a building's longer side): one value, or
        /// a range A..B from which each world's size is drawn by its seed (the stack's map
        /// is 10 m).
        #[arg(long, default_value = "8", value_parser = parse_size_range)]
        size_m: (f64, f64),
        /// Rooms per maze (fewer when they do not fit; default 6); mazes only.
        #[arg(long, value_parser = at_least_one)]
        rooms: Option<usize>,
        /// Runs only the K-th of N slices of the suite (world k when k mod N = K), its
        /// rows in --out; `--merge` prints the whole table from the N folders.
        #[arg(long, value_parser = Shard::parse)]
        shard: Option<Shard>,
        /// Prints the table of the shards whose output folders are given, as one run of
        /// the whole suite prints it, and runs nothing.
        #[arg(long, num_args = 1.., value_name = "DIR", conflicts_with_all = ["shard", "scenario", "jobs"])]
        merge: Option<Vec<PathBuf>>,
        /// Output directory: each world's outputs in DIR/arena_<seed>, the rows in
        /// DIR/suite_rows_K_of_N.ron.
        #[arg(long, default_value = "out/explore_suite")]
        out: PathBuf,
        /// An exploring scenario whose stack, robot, lidar, odometry noise, duration and
        /// seed every world uses (its world and start are replaced; default: the
        /// embedded scenarios/dungeon_explorer.ron).
        #[arg(long)]
        scenario: Option<PathBuf>,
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
        #[arg(long, default_value_t = 0.1, value_parser = positive_metres)]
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
        /// Worker threads for the data-parallel stages (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Drives the real MBot: the control board and the RPLidar over serial, the stack at
    /// 10 Hz on the wall clock, every received message recorded to an LCM log (replay
    /// it with `botlab replay LOG`). Ctrl-C or SIGTERM stops the robot, then exits.
    Robot(RobotArgs),
    /// Shows a finished run's or replay's outputs (map, trajectories, localization.csv)
    /// in the cockpit, with a time slider; serves until Ctrl-C.
    View {
        /// The output folder (`out/<name>` of `run` or `replay`).
        dir: PathBuf,
        /// Where to serve (default 127.0.0.1:8714).
        #[arg(long, default_value = "127.0.0.1", value_parser = crate::view::parse_view_addr)]
        addr: std::net::SocketAddr,
    },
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
    /// Prints the complete default stack configuration (the `stack:` part of a scenario,
    /// or a `--stack` file) as commented RON that loads back unchanged.
    Config {
        /// Without the comments.
        #[arg(long)]
        plain: bool,
    },
    /// Runs the course's A* test suite found in DIR (empty, filled, narrow, wide, convex
    /// with convex_poses_fixed.txt, maze); exits non-zero unless every map passes.
    AstarTest {
        /// The folder of the suite's .map and _poses.txt files.
        dir: PathBuf,
        /// Times each query this many times (the timings are per call).
        #[arg(long, default_value_t = 1, value_parser = at_least_one)]
        repeats: usize,
    },
}

/// Benchmarks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum BenchKind {
    /// Particles at 10 Hz.
    Particles,
}

/// The stack's mode, on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ModeArg {
    /// Localize on the map being built, then update it.
    Slam,
    /// Localize on `--map`, which is never changed.
    Localization,
    /// Build a map from the `--poses` channel.
    Mapping,
}

/// `--scan-period`: seconds, or `auto`.
pub fn parse_scan_period(s: &str) -> Result<f64, String> {
    if s == "auto" {
        return Ok(crate::replay::stream::ScanTiming::AUTO);
    }
    match s.parse::<f64>() {
        Ok(p) if p >= 0.0 => Ok(p),
        _ => Err(format!("`{s}` is not a period in seconds >= 0 nor `auto`")),
    }
}

/// Arguments of `botlab replay`.
#[derive(clap::Args, Debug)]
pub struct ReplayArgs {
    /// The log: a course LCM event log, or a RON recording (`.ron`) of `botlab run --record`.
    pub log: PathBuf,
    /// Mode.
    #[arg(long, value_enum, default_value = "slam")]
    pub mode: ModeArg,
    /// A course .map to localize on (localization) or to continue (slam).
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// Channel of known poses for mapping mode (default TRUE_POSE when the log has it;
    /// a channel named here and absent from the log is an error).
    #[arg(long)]
    pub poses: Option<String>,
    /// Particle count.
    #[arg(long, value_parser = at_least_one)]
    pub particles: Option<usize>,
    /// Seed (default: the recording's, or 1).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output directory (default out/<log name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Seconds added to every scan's stamp (the lidar's clock against the odometry's).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub lidar_offset: f64,
    /// Seconds added to the reference poses' (TRUE_POSE) stamps before scoring: the
    /// motion capture's latency against the odometry's clock.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub reference_offset: f64,

    /// CARMEN logs: replace the odometry by the laser poses plus seeded drift (5 % of
    /// translation, 5 % of rotation, 2 deg per metre), for logs whose poses are corrected.
    #[arg(long)]
    pub synthetic_odometry: Option<u64>,
    /// Spread single-stamp scans over this period, s, the turn ending at its stamp
    /// (`auto`: the median interval between scans; 0: keep the stamps).
    #[arg(long, default_value = "0", value_parser = parse_scan_period)]
    pub scan_period: f64,
    /// Model set.
    #[arg(long, value_enum, default_value_t)]
    pub models: Models,
    /// The stack's parameters, a RON file of the `stack:` part of a scenario (the mode
    /// and particle flags still apply over it).
    #[arg(long)]
    pub stack: Option<PathBuf>,
    /// Worker threads.
    #[arg(long, value_parser = at_least_one)]
    pub threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Watching and pacing the replay.
    #[command(flatten)]
    pub live: LiveArgs,
}

/// How a stepped run (`run`, `replay`) is watched and paced while it happens (see
/// [`crate::cli::live`]).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct LiveArgs {
    /// Stepped time against the wall clock: `1` real time, `10` ten times faster, `max`
    /// as fast as the CPU allows (the default).
    #[arg(long, value_parser = Speed::parse)]
    pub speed: Option<Speed>,
    /// Put the run on LCM both ways in `--lcm-profile`'s channels and types: publish it
    /// (SLAM_POSE, SLAM_PARTICLES, SLAM_MAP once a second, LIDAR, odometry, TRUE_POSE,
    /// CONTROLLER_PATH, EXPLORATION_STATUS; in 2024 also SLAM_STATUS and MSG_CONFIRM),
    /// and act on what other programs publish (paths on CONTROLLER_PATH; in 2024
    /// PATH_REQUEST goals, MBOT_SYSTEM_RESET modes and MBOT_VEL_CMD teleop; in 2021
    /// MBOT_MOTOR_COMMAND teleop). URL: LCM's multicast URL (default LCM's own,
    /// udpm://239.255.76.67:7667?ttl=0: this host only). Give the URL as `--lcm=URL` or
    /// after the log/scenario.
    #[arg(long, value_name = "URL", num_args = 0..=1,
          default_missing_value = crate::lcm::udpm::DEFAULT_URL, value_parser = UdpmUrl::parse)]
    pub lcm: Option<UdpmUrl>,
    /// The LCM generation `--lcm` speaks: `2024` (MBOT_ODOMETRY, twist2D_t velocity
    /// commands on MBOT_VEL_CMD, SLAM_STATUS, MBOT_SYSTEM_RESET, PATH_REQUEST,
    /// MSG_CONFIRM; lidar thetas counter-clockwise; wall-clock utimes; mbot_gui, the
    /// stock drivers) or `2021` (ODOMETRY, MBOT_MOTOR_COMMAND, clockwise thetas, the
    /// run's clock; botgui).
    #[arg(long, value_enum, default_value = "2024")]
    pub lcm_profile: crate::lcm::profile::LcmProfile,
    /// Serve the cockpit (a web page: map, rays, particles, traces, status; goals, Drive
    /// Mode, pause, step, speed) on ADDR (default 127.0.0.1:8714; another address than
    /// loopback needs the token printed at start for controls). Paces at real time
    /// unless `--speed` says otherwise; the run stays up after its task until its time
    /// limit or Ctrl-C. Put it last or write `--view=ADDR`.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "127.0.0.1",
          value_parser = crate::view::parse_view_addr)]
    pub view: Option<std::net::SocketAddr>,
    /// Serve the mbot_bridge protocol (the MBot Web App's and the Python
    /// `mbot_bridge.api.MBot`'s JSON over WebSocket) on ADDR (default 127.0.0.1:5005):
    /// clients read SLAM_POSE, MBOT_ODOMETRY, LIDAR, SLAM_PARTICLES, SLAM_MAP,
    /// CONTROLLER_PATH and SLAM_STATUS, and drive (MBOT_VEL_CMD), send paths
    /// (CONTROLLER_PATH), goals (PATH_REQUEST) and mode switches (MBOT_SYSTEM_RESET).
    /// No authentication, as the stock bridge: a warning is printed for an address other
    /// than loopback. Paces at real time unless `--speed` says otherwise. Put it last or
    /// write `--bridge=ADDR`.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "127.0.0.1",
          value_parser = crate::bridge::parse_bridge_addr)]
    pub bridge: Option<std::net::SocketAddr>,
    /// Serve the run to Foxglove or Lichtblick (the Foxglove WebSocket protocol; open a
    /// connection to ws://ADDR) on ADDR (default 127.0.0.1:8765): the map, scan, poses,
    /// frames, particles, plan and status in Foxglove's schemas; a published pose is a
    /// goal and a twist drives (from this host only; refused on a replay). Paces at real
    /// time unless `--speed` says otherwise. Put it last or write `--foxglove=ADDR`.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "127.0.0.1",
          value_parser = crate::foxglove::parse_foxglove_addr)]
    pub foxglove: Option<std::net::SocketAddr>,
    /// Do not write `run.mcap` (the run in Foxglove's schemas, for Foxglove or
    /// Lichtblick; about 3.6 MB per minute of run).
    #[arg(long)]
    pub no_mcap: bool,
}

/// The task of `botlab robot`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RobotTaskArg {
    /// Frontier exploration with SLAM, then back to the start.
    Explore,
    /// The config's Looper laps (SLAM; localization on `--map` if given).
    Looper,
    /// Localize on `--map` and stay put until stopped.
    Localize,
}

/// Arguments of `botlab robot`.
#[derive(clap::Args, Debug)]
pub struct RobotArgs {
    /// The robot config (RON; see assets/robot/mbot_classic.ron).
    pub config: PathBuf,
    /// What to do.
    #[arg(long, value_enum, default_value = "looper")]
    pub task: RobotTaskArg,
    /// A course .map to localize on.
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// The LCM log of everything received (default out/robot/robot.log).
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Output directory for the trajectories and map (default out/robot).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Stop after this many seconds.
    #[arg(long, value_parser = positive_seconds)]
    pub duration: Option<f64>,
    /// Run beside the stock serial server and lidar driver: take LIDAR and
    /// MBOT_ODOMETRY (ODOMETRY with `--lcm-profile 2021`) from LCM at URL instead of the
    /// serial ports, and send the command as MBOT_VEL_CMD (MBOT_MOTOR_COMMAND) every 50
    /// ms; the watchdog stops the robot when either stream stops. URL default
    /// udpm://239.255.76.67:7667?ttl=0. Put it last or write `--over-lcm=URL`.
    #[arg(long, value_name = "URL", num_args = 0..=1,
          default_missing_value = crate::lcm::udpm::DEFAULT_URL, value_parser = UdpmUrl::parse)]
    pub over_lcm: Option<UdpmUrl>,
    /// Watching the robot (`--speed` does not apply: it runs on the wall clock).
    #[command(flatten)]
    pub live: LiveArgs,
}

/// Parses `X,Y`.
pub fn parse_point(s: &str) -> Result<(f64, f64), String> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| format!("`{s}`: expected X,Y"))?;
    let p = |v: &str| v.trim().parse::<f64>().map_err(|e| format!("`{v}`: {e}"));
    Ok((p(x)?, p(y)?))
}

/// `--size-m`: metres, `A` or `A..B` (`0 < A <= B`).
pub fn parse_size_range(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s.split_once("..").unwrap_or((s, s));
    let (a, b) = (positive_metres(a.trim())?, positive_metres(b.trim())?);
    if a > b {
        return Err(format!("`{s}`: the range's low end is above its high end"));
    }
    Ok((a, b))
}

/// A count flag: a whole number of at least 1 (`--particles 0` is refused at the flag).
pub fn at_least_one(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        Ok(_) => Err("must be at least 1".into()),
        Err(e) => Err(format!("not a whole number: {e}")),
    }
}

fn positive(s: &str, unit: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(_) => Err(format!("must be a finite number of {unit} > 0")),
        Err(e) => Err(format!("not a number: {e}")),
    }
}

/// A length flag, metres, finite and > 0.
pub fn positive_metres(s: &str) -> Result<f64, String> {
    positive(s, "metres")
}

/// A duration flag, seconds, finite and > 0.
pub fn positive_seconds(s: &str) -> Result<f64, String> {
    positive(s, "seconds")
}

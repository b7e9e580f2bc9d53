//! `botlab explore-suite`: the Dungeon Explorer on generated worlds it was never tuned
//! to. World `k` (0-based) of a suite with seed `S` is `arena_gen` with seed `S + k`, of
//! the suite's kind (mazes, buildings, or both: `Mixed` makes the even seeds mazes and
//! the odd ones buildings) and a size drawn from the suite's range by its seed alone;
//! each runs a base scenario (`scenarios/dungeon_explorer.ron` unless told otherwise)
//! with only the world and the start changed, its outputs in `DIR/arena_<seed>/`.
//!
//! Runs are spread over `jobs` worker threads taking the next world in turn; each run
//! depends only on its world and the scenario's seed, and rows are kept in suite order,
//! so the table is the same whatever `jobs` is (only the wall times differ). A shard
//! `K/N` runs the worlds `k` with `k mod N = K`, so N machines running the N shards of
//! one suite and a merge of their folders (`suite_table::merge`) print the table of one
//! machine.

use std::fmt;
use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::Result;
use serde::{Deserialize, Serialize};

use super::suite_table::{RowLine, RowsFile, SuiteRecord, SuiteSet, SuiteTable};
use crate::core::rng::splitmix64;
use crate::output::report::Metrics;
use crate::run::scenario::{Scenario, WorldSource};
use crate::run::sim::{RunOptions, run_scenario};
use crate::sim::arena_gen::{Arena, ArenaConfig, ArenaKind, generate};

/// What the issue asks of every arena and of the suite (issue 12).
pub mod targets {
    /// Least explored share of each arena's reachable free area.
    pub const EXPLORED_EACH: f64 = 0.95;
    /// Least mean explored share.
    pub const EXPLORED_MEAN: f64 = 0.98;
    /// Largest true home error of an arena, m.
    pub const HOME_EACH_M: f64 = 0.05;
    /// Largest mean true home error, m.
    pub const HOME_MEAN_M: f64 = 0.03;
    /// Largest mean SLAM pose error over the suite, m.
    pub const POSE_MEAN_M: f64 = 0.04;
    /// Largest SLAM pose error at any time in any arena, m.
    pub const POSE_MAX_M: f64 = 0.15;
    /// Largest share of wrong map cells of an arena.
    pub const WRONG_EACH: f64 = 0.01;
}

/// Which worlds a suite generates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
pub enum SuiteKind {
    /// Rooms and corridors carved out of rock (`arena_gen`'s maze).
    #[default]
    Maze,
    /// Buildings cut into rooms by partitions with doors (`building_gen`).
    Building,
    /// Mazes on even seeds, buildings on odd ones.
    Mixed,
}

impl SuiteKind {
    /// The kind of the world of `seed`.
    pub fn of_seed(self, seed: u64) -> ArenaKind {
        match self {
            Self::Maze => ArenaKind::Maze,
            Self::Building => ArenaKind::Building,
            Self::Mixed if seed % 2 == 0 => ArenaKind::Maze,
            Self::Mixed => ArenaKind::Building,
        }
    }
}

/// A slice of a suite: the worlds `k` with `k mod count = index`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shard {
    /// Which slice, `0..count`.
    pub index: usize,
    /// Slices in all.
    pub count: usize,
}

impl Default for Shard {
    fn default() -> Self {
        Self { index: 0, count: 1 }
    }
}

impl Shard {
    /// Parses `K/N` (`0 <= K < N`).
    ///
    /// # Errors
    /// Anything else, said.
    pub fn parse(s: &str) -> Result<Self, String> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("`{s}`: expected K/N, e.g. 0/4"))?;
        let num = |v: &str| {
            v.trim()
                .parse::<usize>()
                .map_err(|e| format!("`{s}`: `{v}` {e}"))
        };
        let (index, count) = (num(k)?, num(n)?);
        if index >= count {
            return Err(format!("`{s}`: K must be in 0..N (N = {count})"));
        }
        Ok(Self { index, count })
    }

    /// Whether world `k` of the suite is in this slice.
    pub fn holds(&self, k: usize) -> bool {
        k % self.count == self.index
    }
}

/// The size of the world of `seed` in `range` (m): the low end when the range is one
/// value, else drawn from the seed alone, to the centimetre.
pub fn size_of_seed(seed: u64, range: (f64, f64)) -> f64 {
    let (lo, hi) = range;
    if hi <= lo {
        return lo;
    }
    let u = (splitmix64(seed ^ 0x5_12E) >> 11) as f64 / (1u64 << 53) as f64;
    (100.0 * (lo + (hi - lo) * u)).round() / 100.0
}

/// The suite's parameters.
#[derive(Clone, Debug)]
pub struct SuiteOptions {
    /// Worlds to generate and run (in the whole suite, all shards).
    pub worlds: usize,
    /// Seed of the first world (the others follow).
    pub seed: u64,
    /// Runs at once.
    pub jobs: usize,
    /// Which worlds.
    pub kind: SuiteKind,
    /// The worlds' size range (`ArenaConfig::size_m`), m: one value when both ends are
    /// equal.
    pub size_m: (f64, f64),
    /// The worlds' parameters: the maze fields for mazes, `building` for buildings (kind,
    /// seed and size are replaced).
    pub arena: ArenaConfig,
    /// The slice of the suite to run (all of it by default).
    pub shard: Shard,
    /// The scenario each world runs with its world and start replaced: its stack, robot,
    /// lidar, odometry noise, duration and seed (the embedded Dungeon Explorer by default).
    pub base: Scenario,
    /// Where each world's outputs go (`DIR/arena_<seed>`), and the rows file.
    pub out_dir: PathBuf,
    /// Print each row as its run ends (to stderr, in finishing order).
    pub progress: bool,
}

impl SuiteOptions {
    /// The world `k` (0-based) of the suite.
    pub fn arena(&self, k: usize) -> ArenaConfig {
        let seed = self.seed.wrapping_add(k as u64);
        let size_m = size_of_seed(seed, self.size_m);
        match self.kind.of_seed(seed) {
            ArenaKind::Maze => ArenaConfig {
                kind: ArenaKind::Maze,
                seed,
                size_m,
                building: Default::default(),
                ..self.arena
            },
            ArenaKind::Building => ArenaConfig {
                kind: ArenaKind::Building,
                seed,
                size_m,
                meters_per_cell: self.arena.meters_per_cell,
                building: self.arena.building,
                ..Default::default()
            },
        }
    }

    /// The suite's seeded set (what its shards share).
    pub fn set(&self) -> SuiteSet {
        SuiteSet {
            worlds: self.worlds,
            seed: self.seed,
            kind: self.kind,
            size_m: self.size_m,
            scenario: ron::to_string(&self.base).unwrap_or_default(),
        }
    }
}

/// One world's figures.
#[derive(Clone, Debug)]
pub struct SuiteRow {
    /// Its place in the suite (0-based).
    pub index: usize,
    /// Its parameters.
    pub arena: ArenaConfig,
    /// Rooms in it.
    pub rooms: usize,
    /// The run's figures.
    pub metrics: Metrics,
}

impl SuiteRow {
    /// The world's seed.
    pub fn arena_seed(&self) -> u64 {
        self.arena.seed
    }

    /// The row as the table prints it.
    pub fn record(&self) -> SuiteRecord {
        let m = &self.metrics;
        SuiteRecord {
            index: self.index,
            arena_seed: self.arena.seed,
            kind: self.arena.kind,
            size_m: self.arena.size_m,
            rooms: self.rooms,
            exploration_state: m.exploration_state,
            explored_fraction: m.explored_fraction,
            home_error_m: m.home_error_m,
            collisions: m.collisions,
            sim_time_s: m.sim_time_s,
            wall_time_s: m.wall_time_s,
            pose_error_mean_m: m.pose_error_mean_m,
            pose_error_max_m: m.pose_error_max_m,
            heading_error_mean_deg: m.heading_error_mean_deg,
            wrong_cell_fraction: m.wrong_cell_fraction,
            stage_ms: m.stage_ms.clone(),
            map_size: Some(m.map_size),
            peak_rss_mib: m.peak_rss_mib,
        }
    }
}

/// The rows of the suite (or of its shard), in suite order, and its wall time.
#[derive(Clone, Debug)]
pub struct SuiteReport {
    /// One row per world run.
    pub rows: Vec<SuiteRow>,
    /// Wall time of the whole suite, s.
    pub wall_time_s: f64,
    /// Runs at once.
    pub jobs: usize,
    /// The slice run.
    pub shard: Shard,
}

impl SuiteReport {
    /// The table of the rows.
    pub fn table(&self) -> SuiteTable {
        SuiteTable {
            rows: self.rows.iter().map(SuiteRow::record).collect(),
            wall_time_s: self.wall_time_s,
            jobs: self.jobs,
            shards: 1,
        }
    }

    /// The targets missed, each as a line (empty: all met).
    pub fn missed_targets(&self) -> Vec<String> {
        self.table().missed_targets()
    }
}

impl fmt::Display for SuiteReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.table())
    }
}

/// Simulated time allowed per square metre of a world's free area, s: twice what the
/// largest buildings took (about 10 s/m² for 15-20 m ones), so a run ends by exploring,
/// not by the clock.
pub const SECONDS_PER_FREE_M2: f64 = 20.0;

/// The scenario of one world: `base`, with the world and its start, and at least
/// [`SECONDS_PER_FREE_M2`] of simulated time per square metre of its free area (the
/// course-sized mazes keep the base's duration).
pub fn arena_scenario(base: &Scenario, arena: &ArenaConfig) -> Result<(Scenario, Arena)> {
    let generated = generate(arena).map_err(anyhow::Error::msg)?;
    let mut s = base.clone();
    s.name = format!("arena_{}", arena.seed);
    s.world = WorldSource::Generated(*arena);
    s.start = generated.start;
    let res = generated.grid.geometry.meters_per_cell;
    let free_m2 = generated.grid.cells.iter().filter(|&&c| c < 0).count() as f64 * res * res;
    s.duration_s = s.duration_s.max(SECONDS_PER_FREE_M2 * free_m2);
    Ok((s, generated))
}

/// Runs the suite's shard (all of it by default) and writes its rows file into
/// `out_dir`.
///
/// # Errors
/// The first world whose generation or run failed (setting up, writing outputs), or
/// the rows file could not be written.
pub fn run_suite(opts: &SuiteOptions) -> Result<SuiteReport> {
    let started = std::time::Instant::now();
    let mine: Vec<usize> = (0..opts.worlds).filter(|&k| opts.shard.holds(k)).collect();
    let next = AtomicUsize::new(0);
    let rows: Mutex<Vec<Option<Result<SuiteRow>>>> =
        Mutex::new((0..mine.len()).map(|_| None).collect());
    let jobs = opts.jobs.clamp(1, mine.len().max(1));
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= mine.len() {
                        break;
                    }
                    let row = run_one(opts, mine[i]);
                    if opts.progress
                        && let Ok(r) = &row
                    {
                        eprintln!("{}", RowLine(&r.record()));
                    }
                    rows.lock().expect("no worker panicked")[i] = Some(row);
                }
            });
        }
    });
    let rows = rows
        .into_inner()
        .expect("no worker panicked")
        .into_iter()
        .map(|r| r.expect("every world ran"))
        .collect::<Result<Vec<_>>>()?;
    let report = SuiteReport {
        rows,
        wall_time_s: started.elapsed().as_secs_f64(),
        jobs,
        shard: opts.shard,
    };
    RowsFile {
        set: opts.set(),
        shard: opts.shard,
        rows: report.table().rows,
        wall_time_s: report.wall_time_s,
        jobs,
    }
    .write(&opts.out_dir)?;
    Ok(report)
}

fn run_one(opts: &SuiteOptions, k: usize) -> Result<SuiteRow> {
    let arena = opts.arena(k);
    let (scenario, generated) = arena_scenario(&opts.base, &arena)?;
    let dir = opts.out_dir.join(&scenario.name);
    let metrics = run_scenario(
        &scenario,
        &RunOptions {
            out_dir: Some(dir.clone()),
            ..Default::default()
        },
    )?;
    // The true world beside the map, to compare (`botlab plan` reads it too).
    crate::mapping::map_file::write_map(&generated.grid, &dir.join("world.map"))?;
    Ok(SuiteRow {
        index: k,
        arena,
        rooms: generated.rooms.len(),
        metrics,
    })
}

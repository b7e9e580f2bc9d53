//! `botlab explore-suite`: the Dungeon Explorer on generated arenas it was never tuned
//! to. Arena `k` (0-based) of a suite with seed `S` is `arena_gen` with seed `S + k`;
//! each runs a base scenario (`scenarios/dungeon_explorer.ron` unless told otherwise)
//! with only the world and the start changed, its outputs in `DIR/arena_<seed>/`. Runs are spread over `jobs` worker
//! threads taking the next arena in turn; each run depends only on its arena and the
//! scenario's seed, and rows are kept in arena order, so the table is the same whatever
//! `jobs` is (only the wall times differ).

use std::fmt;
use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::Result;

use crate::exploration::ExplorationState;
use crate::output::report::Metrics;
use crate::run::scenario::{Scenario, WorldSource};
use crate::run::sim::{RunOptions, run_scenario};
use crate::sim::arena_gen::{Arena, ArenaConfig, generate};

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

/// The suite's parameters.
#[derive(Clone, Debug)]
pub struct SuiteOptions {
    /// Arenas to generate and run.
    pub worlds: usize,
    /// Seed of the first arena (the others follow).
    pub seed: u64,
    /// Runs at once.
    pub jobs: usize,
    /// The arenas' parameters (their seed is replaced).
    pub arena: ArenaConfig,
    /// The scenario each arena runs with its world and start replaced: its stack, robot,
    /// lidar, odometry noise, duration and seed (the embedded Dungeon Explorer by default).
    pub base: Scenario,
    /// Where each arena's outputs go (`DIR/arena_<seed>`).
    pub out_dir: PathBuf,
    /// Print each row as its run ends (to stderr, in finishing order).
    pub progress: bool,
}

/// One arena's figures.
#[derive(Clone, Debug)]
pub struct SuiteRow {
    /// The arena's seed.
    pub arena_seed: u64,
    /// Rooms in it.
    pub rooms: usize,
    /// The run's figures.
    pub metrics: Metrics,
}

impl SuiteRow {
    fn explored(&self) -> f64 {
        self.metrics.explored_fraction.unwrap_or(0.0)
    }
    fn home(&self) -> f64 {
        self.metrics.home_error_m.unwrap_or(f64::INFINITY)
    }
    fn pose_max(&self) -> f64 {
        self.metrics.pose_error_max_m.unwrap_or(f64::INFINITY)
    }
    fn wrong(&self) -> f64 {
        self.metrics.wrong_cell_fraction.unwrap_or(1.0)
    }
}

/// The suite's rows, in arena order, and its wall time.
#[derive(Clone, Debug)]
pub struct SuiteReport {
    /// One row per arena.
    pub rows: Vec<SuiteRow>,
    /// Wall time of the whole suite, s.
    pub wall_time_s: f64,
    /// Runs at once.
    pub jobs: usize,
}

/// The scenario of one arena: `base`, with the arena's world and start.
pub fn arena_scenario(base: &Scenario, arena: &ArenaConfig) -> Result<(Scenario, Arena)> {
    let generated = generate(arena).map_err(anyhow::Error::msg)?;
    let mut s = base.clone();
    s.name = format!("arena_{}", arena.seed);
    s.world = WorldSource::Generated(*arena);
    s.start = generated.start;
    Ok((s, generated))
}

/// Runs the suite.
///
/// # Errors
/// The first arena whose generation or run failed (setting up, writing outputs).
pub fn run_suite(opts: &SuiteOptions) -> Result<SuiteReport> {
    let started = std::time::Instant::now();
    let next = AtomicUsize::new(0);
    let rows: Mutex<Vec<Option<Result<SuiteRow>>>> =
        Mutex::new((0..opts.worlds).map(|_| None).collect());
    let jobs = opts.jobs.clamp(1, opts.worlds.max(1));
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| {
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    if k >= opts.worlds {
                        break;
                    }
                    let row = run_one(opts, k);
                    if opts.progress
                        && let Ok(r) = &row
                    {
                        eprintln!("{}", RowLine(r));
                    }
                    rows.lock().expect("no worker panicked")[k] = Some(row);
                }
            });
        }
    });
    let rows = rows
        .into_inner()
        .expect("no worker panicked")
        .into_iter()
        .map(|r| r.expect("every arena ran"))
        .collect::<Result<Vec<_>>>()?;
    Ok(SuiteReport {
        rows,
        wall_time_s: started.elapsed().as_secs_f64(),
        jobs,
    })
}

fn run_one(opts: &SuiteOptions, k: usize) -> Result<SuiteRow> {
    let arena = ArenaConfig {
        seed: opts.seed.wrapping_add(k as u64),
        ..opts.arena
    };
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
        arena_seed: arena.seed,
        rooms: generated.rooms.len(),
        metrics,
    })
}

/// The header of the table.
pub const HEADER: &str = "arena   rooms  state                 explored  home_m  coll  sim_s   wall_s  pose_mean_m  pose_max_m  wrong_%";

/// One row of the table.
pub struct RowLine<'a>(pub &'a SuiteRow);

impl fmt::Display for RowLine<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let r = self.0;
        let m = &r.metrics;
        let state = m
            .exploration_state
            .map_or("-".to_string(), |s| format!("{s:?}"));
        write!(
            f,
            "{:<7} {:>5}  {:<21} {:>7.1}%  {:>6.4}  {:>4}  {:>6.1}  {:>6.1}  {:>11.4}  {:>10.4}  {:>7.2}",
            r.arena_seed,
            r.rooms,
            state,
            100.0 * r.explored(),
            r.home(),
            m.collisions.unwrap_or(0),
            m.sim_time_s,
            m.wall_time_s,
            m.pose_error_mean_m.unwrap_or(f64::NAN),
            r.pose_max(),
            100.0 * r.wrong()
        )
    }
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    if n == 0 { f64::NAN } else { s / n as f64 }
}

fn max(v: impl Iterator<Item = f64>) -> f64 {
    v.fold(f64::NEG_INFINITY, f64::max)
}

impl SuiteReport {
    /// Mean explored share.
    pub fn explored_mean(&self) -> f64 {
        mean(self.rows.iter().map(SuiteRow::explored))
    }

    /// The targets missed, each as a line (empty: all met).
    pub fn missed_targets(&self) -> Vec<String> {
        use targets::*;
        let mut out = Vec::new();
        for r in &self.rows {
            let s = r.arena_seed;
            if r.explored() < EXPLORED_EACH {
                out.push(format!("arena {s}: explored {:.1} %", 100.0 * r.explored()));
            }
            if r.metrics.collisions.unwrap_or(0) > 0 {
                out.push(format!("arena {s}: {:?} collisions", r.metrics.collisions));
            }
            if r.home() > HOME_EACH_M {
                out.push(format!("arena {s}: home error {:.4} m", r.home()));
            }
            if r.pose_max() > POSE_MAX_M {
                out.push(format!("arena {s}: pose error max {:.4} m", r.pose_max()));
            }
            if r.wrong() > WRONG_EACH {
                out.push(format!("arena {s}: wrong cells {:.2} %", 100.0 * r.wrong()));
            }
        }
        let home_mean = mean(self.rows.iter().map(SuiteRow::home));
        let pose_mean = mean(self.rows.iter().filter_map(|r| r.metrics.pose_error_mean_m));
        if self.explored_mean() < EXPLORED_MEAN {
            out.push(format!(
                "mean explored {:.2} %",
                100.0 * self.explored_mean()
            ));
        }
        if home_mean > HOME_MEAN_M {
            out.push(format!("mean home error {home_mean:.4} m"));
        }
        if pose_mean > POSE_MEAN_M {
            out.push(format!("mean pose error {pose_mean:.4} m"));
        }
        out
    }
}

impl fmt::Display for SuiteReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{HEADER}")?;
        for r in &self.rows {
            writeln!(f, "{}", RowLine(r))?;
        }
        let rows = &self.rows;
        let completed = rows
            .iter()
            .filter(|r| r.metrics.exploration_state == Some(ExplorationState::Completed))
            .count();
        let mut sim: Vec<f64> = rows.iter().map(|r| r.metrics.sim_time_s).collect();
        sim.sort_by(f64::total_cmp);
        let median = sim.get(sim.len() / 2).copied().unwrap_or(f64::NAN);
        writeln!(
            f,
            "{} arenas, {completed} Completed; explored mean {:.2} %, min {:.2} %; home error mean {:.4} m, max {:.4} m; collisions {}",
            rows.len(),
            100.0 * self.explored_mean(),
            100.0
                * rows
                    .iter()
                    .map(SuiteRow::explored)
                    .fold(f64::INFINITY, f64::min),
            mean(rows.iter().map(SuiteRow::home)),
            max(rows.iter().map(SuiteRow::home)),
            rows.iter()
                .map(|r| r.metrics.collisions.unwrap_or(0))
                .sum::<u64>()
        )?;
        writeln!(
            f,
            "pose error mean {:.4} m, max {:.4} m; heading error mean {:.2} deg; wrong cells mean {:.3} %, max {:.3} %",
            mean(rows.iter().filter_map(|r| r.metrics.pose_error_mean_m)),
            max(rows.iter().map(SuiteRow::pose_max)),
            mean(rows.iter().filter_map(|r| r.metrics.heading_error_mean_deg)),
            100.0 * mean(rows.iter().map(SuiteRow::wrong)),
            100.0 * max(rows.iter().map(SuiteRow::wrong))
        )?;
        writeln!(
            f,
            "sim time median {median:.1} s, worst {:.1} s; suite wall time {:.1} s on {} jobs",
            sim.last().copied().unwrap_or(f64::NAN),
            self.wall_time_s,
            self.jobs
        )?;
        let missed = self.missed_targets();
        if missed.is_empty() {
            writeln!(f, "targets: all met")
        } else {
            writeln!(f, "targets missed ({}):", missed.len())?;
            for m in missed {
                writeln!(f, "  {m}")?;
            }
            Ok(())
        }
    }
}

//! The table of `botlab explore-suite`: one row per world, the means, the targets it
//! missed; and the rows file each suite (or shard of one) writes into its output folder,
//! `suite_rows_K_of_N.ron`, from which `--merge` prints the one table of many shards.
//!
//! The rows file holds only what the table needs (not the runs' whole metrics), so a
//! merge reads shards written by another build as long as the table is the same.

use std::fmt;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

use super::explore_suite::{Shard, SuiteKind, targets};
use crate::core::stage_times::StageCost;
use crate::exploration::ExplorationState;
use crate::output::report::MapSize;
use crate::sim::arena_gen::ArenaKind;

/// One world's row, as the table prints it and the rows file keeps it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuiteRecord {
    /// The world's place in the suite (0-based).
    pub index: usize,
    /// Its seed.
    pub arena_seed: u64,
    /// Its kind.
    pub kind: ArenaKind,
    /// Its size (`ArenaConfig::size_m`), m.
    pub size_m: f64,
    /// Rooms in it.
    pub rooms: usize,
    /// How the exploration ended.
    pub exploration_state: Option<ExplorationState>,
    /// Share of the reachable free area mapped.
    pub explored_fraction: Option<f64>,
    /// True distance from the start at the end, m.
    pub home_error_m: Option<f64>,
    /// Collisions.
    pub collisions: Option<u64>,
    /// Simulated time, s.
    pub sim_time_s: f64,
    /// Wall time of the run, s (the one figure that differs between machines).
    pub wall_time_s: f64,
    /// SLAM pose error, mean over the run, m.
    pub pose_error_mean_m: Option<f64>,
    /// SLAM pose error, largest, m.
    pub pose_error_max_m: Option<f64>,
    /// SLAM heading error, mean, degrees.
    pub heading_error_mean_deg: Option<f64>,
    /// Share of the map's cells that are wrong.
    pub wrong_cell_fraction: Option<f64>,
    /// Wall time of each stage per tick (machine-dependent, like `wall_time_s`).
    #[serde(default)]
    pub stage_ms: Vec<StageCost>,
    /// The map's size at the end.
    #[serde(default)]
    pub map_size: Option<MapSize>,
    /// Peak resident memory of the run's process, MiB (the suite runs worlds in one
    /// process, so this is the suite's peak so far).
    #[serde(default)]
    pub peak_rss_mib: Option<f64>,
}

impl SuiteRecord {
    fn explored(&self) -> f64 {
        self.explored_fraction.unwrap_or(0.0)
    }
    fn home(&self) -> f64 {
        self.home_error_m.unwrap_or(f64::INFINITY)
    }
    fn pose_max(&self) -> f64 {
        self.pose_error_max_m.unwrap_or(f64::INFINITY)
    }
    fn wrong(&self) -> f64 {
        self.wrong_cell_fraction.unwrap_or(1.0)
    }
}

/// What a suite, or one shard of it, writes into its output folder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RowsFile {
    /// The whole suite's set: worlds, first seed, kind, size range, base scenario; the
    /// shards of one suite agree on it.
    pub set: SuiteSet,
    /// Which slice this is.
    pub shard: Shard,
    /// The rows of this slice, in suite order.
    pub rows: Vec<SuiteRecord>,
    /// Wall time of this slice, s.
    pub wall_time_s: f64,
    /// Runs at once in it.
    pub jobs: usize,
}

/// The seeded set of worlds a suite runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuiteSet {
    /// Worlds in the whole suite.
    pub worlds: usize,
    /// Seed of the first.
    pub seed: u64,
    /// Their kind.
    pub kind: SuiteKind,
    /// Their size range, m.
    pub size_m: (f64, f64),
    /// The base scenario, as RON (its stack, robot, sensors, duration and seed).
    pub scenario: String,
}

impl SuiteSet {
    /// What differs between `self` and `other`, as the fields' names.
    fn differences(&self, other: &Self) -> Vec<&'static str> {
        [
            ("worlds", self.worlds != other.worlds),
            ("seed", self.seed != other.seed),
            ("kind", self.kind != other.kind),
            ("size_m", self.size_m != other.size_m),
            ("scenario", self.scenario != other.scenario),
        ]
        .into_iter()
        .filter(|(_, d)| *d)
        .map(|(n, _)| n)
        .collect()
    }
}

impl RowsFile {
    /// The file's name in its folder.
    pub fn file_name(shard: Shard) -> String {
        format!("suite_rows_{}_of_{}.ron", shard.index, shard.count)
    }

    /// Writes it into `dir`; returns the path.
    ///
    /// # Errors
    /// The folder or the file could not be written.
    pub fn write(&self, dir: &Path) -> Result<PathBuf> {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let path = dir.join(Self::file_name(self.shard));
        let text = ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::new())
            .context("writing the suite's rows")?;
        std::fs::write(&path, text + "\n")
            .with_context(|| format!("writing {}", path.display()))?;
        Ok(path)
    }

    /// Reads the rows files in `dir` (`suite_rows_*.ron`), in name order.
    ///
    /// # Errors
    /// The folder cannot be listed, holds none, or a file does not parse.
    pub fn read_dir(dir: &Path) -> Result<Vec<Self>> {
        let mut names: Vec<PathBuf> = std::fs::read_dir(dir)
            .with_context(|| format!("--merge {}", dir.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with("suite_rows_") && n.ends_with(".ron"))
            })
            .collect();
        names.sort();
        if names.is_empty() {
            bail!(
                "--merge {}: no suite_rows_K_of_N.ron in it (the folder an explore-suite --out wrote)",
                dir.display()
            );
        }
        names
            .iter()
            .map(|p| {
                let text = std::fs::read_to_string(p)
                    .with_context(|| format!("reading {}", p.display()))?;
                crate::core::config_file::parse_ron(&text, &p.display().to_string())
                    .map_err(anyhow::Error::from)
            })
            .collect()
    }
}

/// The suite's table: its rows in suite order, and how long it took.
#[derive(Clone, Debug, PartialEq)]
pub struct SuiteTable {
    /// One row per world.
    pub rows: Vec<SuiteRecord>,
    /// Wall time of the suite (of the longest shard, merged), s.
    pub wall_time_s: f64,
    /// Runs at once (in each shard, merged).
    pub jobs: usize,
    /// Shards it was run in.
    pub shards: usize,
}

/// Merges the rows files of the shards of one suite, found in `dirs`, into its table.
///
/// # Errors
/// A folder without rows files, files of different suites, a shard twice or missing,
/// or a world missing.
pub fn merge(dirs: &[PathBuf]) -> Result<SuiteTable> {
    let mut files = Vec::new();
    for d in dirs {
        files.extend(RowsFile::read_dir(d)?);
    }
    let first = files.first().context("--merge: no folder given")?.clone();
    let count = first.shard.count;
    let mut seen = vec![false; count];
    for f in &files {
        let mut differ = f.set.differences(&first.set);
        if f.shard.count != count {
            differ.push("shard count");
        }
        if !differ.is_empty() {
            bail!(
                "--merge: shard {}/{} is not of the same suite as shard {}/{count}: its {} differ",
                f.shard.index,
                f.shard.count,
                first.shard.index,
                differ.join(", ")
            );
        }
        if std::mem::replace(&mut seen[f.shard.index], true) {
            bail!("--merge: shard {}/{count} given twice", f.shard.index);
        }
    }
    let missing: Vec<String> = (0..count)
        .filter(|&k| !seen[k])
        .map(|k| format!("{k}/{count}"))
        .collect();
    if !missing.is_empty() {
        bail!("--merge: shards missing: {}", missing.join(", "));
    }
    let mut rows: Vec<SuiteRecord> = files.iter().flat_map(|f| f.rows.iter().cloned()).collect();
    rows.sort_by_key(|r| r.index);
    let indices: Vec<usize> = rows.iter().map(|r| r.index).collect();
    if indices != (0..first.set.worlds).collect::<Vec<_>>() {
        bail!(
            "--merge: the shards hold worlds {indices:?}, not 0..{} (a shard stopped early?)",
            first.set.worlds
        );
    }
    Ok(SuiteTable {
        rows,
        wall_time_s: files.iter().map(|f| f.wall_time_s).fold(0.0, f64::max),
        jobs: first.jobs,
        shards: count,
    })
}

/// The header of the table.
pub const HEADER: &str = "arena   kind      size_m  rooms  state                 explored  home_m  coll  sim_s   wall_s  pose_mean_m  pose_max_m  wrong_%";

/// One row of the table.
pub struct RowLine<'a>(pub &'a SuiteRecord);

impl fmt::Display for RowLine<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let r = self.0;
        let state = r
            .exploration_state
            .map_or("-".to_string(), |s| format!("{s:?}"));
        write!(
            f,
            "{:<7} {:<8}  {:>6.2}  {:>5}  {:<21} {:>7.1}%  {:>6.4}  {:>4}  {:>6.1}  {:>6.1}  {:>11.4}  {:>10.4}  {:>7.2}",
            r.arena_seed,
            format!("{:?}", r.kind),
            r.size_m,
            r.rooms,
            state,
            100.0 * r.explored(),
            r.home(),
            r.collisions.unwrap_or(0),
            r.sim_time_s,
            r.wall_time_s,
            r.pose_error_mean_m.unwrap_or(f64::NAN),
            r.pose_max(),
            100.0 * r.wrong()
        )
    }
}

pub(crate) fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    if n == 0 { f64::NAN } else { s / n as f64 }
}

pub(crate) fn max(v: impl Iterator<Item = f64>) -> f64 {
    v.fold(f64::NEG_INFINITY, f64::max)
}

impl SuiteTable {
    /// Mean explored share.
    pub fn explored_mean(&self) -> f64 {
        mean(self.rows.iter().map(SuiteRecord::explored))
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
            if r.collisions.unwrap_or(0) > 0 {
                out.push(format!("arena {s}: {:?} collisions", r.collisions));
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
        let home_mean = mean(self.rows.iter().map(SuiteRecord::home));
        let pose_mean = mean(self.rows.iter().filter_map(|r| r.pose_error_mean_m));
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

    /// The header, the rows and the means: everything the table says but its wall
    /// times and the targets, the same for one machine and for merged shards.
    pub fn rows_and_means(&self) -> String {
        let rows = &self.rows;
        let mut out = format!("{HEADER}\n");
        for r in rows {
            out += &format!("{}\n", RowLine(r));
        }
        let completed = rows
            .iter()
            .filter(|r| r.exploration_state == Some(ExplorationState::Completed))
            .count();
        out += &format!(
            "{} arenas, {completed} Completed; explored mean {:.2} %, min {:.2} %; home error mean {:.4} m, max {:.4} m; collisions {}\n",
            rows.len(),
            100.0 * self.explored_mean(),
            100.0
                * rows
                    .iter()
                    .map(SuiteRecord::explored)
                    .fold(f64::INFINITY, f64::min),
            mean(rows.iter().map(SuiteRecord::home)),
            max(rows.iter().map(SuiteRecord::home)),
            rows.iter().map(|r| r.collisions.unwrap_or(0)).sum::<u64>()
        );
        out += &format!(
            "pose error mean {:.4} m, max {:.4} m; heading error mean {:.2} deg; wrong cells mean {:.3} %, max {:.3} %\n",
            mean(rows.iter().filter_map(|r| r.pose_error_mean_m)),
            max(rows.iter().map(SuiteRecord::pose_max)),
            mean(rows.iter().filter_map(|r| r.heading_error_mean_deg)),
            100.0 * mean(rows.iter().map(SuiteRecord::wrong)),
            100.0 * max(rows.iter().map(SuiteRecord::wrong))
        );
        out
    }
}

impl fmt::Display for SuiteTable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.rows_and_means())?;
        let mut sim: Vec<f64> = self.rows.iter().map(|r| r.sim_time_s).collect();
        sim.sort_by(f64::total_cmp);
        let median = sim.get(sim.len() / 2).copied().unwrap_or(f64::NAN);
        let wall = if self.shards > 1 {
            format!(
                "longest of {} shards {:.1} s on {} jobs each",
                self.shards, self.wall_time_s, self.jobs
            )
        } else {
            format!("{:.1} s on {} jobs", self.wall_time_s, self.jobs)
        };
        writeln!(
            f,
            "sim time median {median:.1} s, worst {:.1} s; suite wall time {wall}",
            sim.last().copied().unwrap_or(f64::NAN),
        )?;
        if self.rows.iter().any(|r| !r.stage_ms.is_empty()) {
            writeln!(f, "cost by world size (wall time per tick, this machine):")?;
            write!(f, "{}", self.cost_table())?;
        }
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

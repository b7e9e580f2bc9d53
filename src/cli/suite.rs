//! `botlab explore-suite`: the suite of generated worlds, a shard of it, or the merge of
//! its shards' folders (`eval::explore_suite`, `eval::suite_table`).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};

use super::commands::exit;
use crate::run::scenario::Scenario;

/// `botlab explore-suite`'s arguments (but `--merge`).
#[derive(Clone, Debug)]
pub struct SuiteArgs {
    /// Worlds in the whole suite.
    pub worlds: usize,
    /// Seed of the first world.
    pub seed: u64,
    /// Runs at once (default: the cores available).
    pub jobs: Option<usize>,
    /// Which worlds.
    pub kind: crate::eval::explore_suite::SuiteKind,
    /// Their size range, m.
    pub size_m: (f64, f64),
    /// Rooms per maze.
    pub rooms: Option<usize>,
    /// The slice to run (all by default).
    pub shard: Option<crate::eval::explore_suite::Shard>,
    /// Output directory.
    pub out: PathBuf,
    /// The base scenario (default: the embedded Dungeon Explorer).
    pub scenario: Option<PathBuf>,
}

/// `botlab explore-suite`: runs the suite (or a shard of it) and prints its table.
pub fn explore_suite(args: SuiteArgs) -> Result<ExitCode> {
    use crate::control::task::Task;
    use crate::eval::explore_suite::{SuiteKind, SuiteOptions, run_suite};
    use crate::eval::suite_table::HEADER;
    use crate::sim::arena_gen::ArenaConfig;
    if args.rooms.is_some() && args.kind == SuiteKind::Building {
        anyhow::bail!("--rooms: mazes only (--kind maze or mixed)");
    }
    let arena = ArenaConfig {
        rooms: args.rooms.unwrap_or(ArenaConfig::default().rooms),
        ..Default::default()
    };
    let base = match &args.scenario {
        Some(p) => {
            let s = Scenario::load(p)?;
            if s.task != Task::Explore || s.prior_map.is_some() {
                anyhow::bail!(
                    "--scenario {}: the suite needs an exploring scenario (task: Explore) \
                     with no prior_map",
                    p.display()
                );
            }
            s
        }
        None => Scenario::default_scenario(),
    };
    let jobs = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let opts = SuiteOptions {
        worlds: args.worlds,
        seed: args.seed,
        jobs,
        kind: args.kind,
        size_m: args.size_m,
        arena,
        shard: args.shard.unwrap_or_default(),
        base,
        out_dir: args.out.clone(),
        progress: true,
    };
    // Every world of the suite is checked up front, so a bad size fails at once.
    for k in 0..opts.worlds {
        let a = opts.arena(k);
        a.validate()
            .map_err(anyhow::Error::msg)
            .with_context(|| format!("--size-m / --rooms: world {k} (seed {})", a.seed))?;
    }
    eprintln!("{HEADER}  (as runs finish)");
    let report = run_suite(&opts)?;
    print!("{report}");
    println!("outputs in {}", args.out.display());
    if opts.shard.count > 1 {
        println!(
            "shard {}/{}: `botlab explore-suite --merge DIR...` with the {} shards' folders prints the whole table",
            opts.shard.index, opts.shard.count, opts.shard.count
        );
    }
    Ok(if report.missed_targets().is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(exit::TASK_FAILED)
    })
}

/// `botlab explore-suite --merge DIR...`: the table of a suite's shards.
pub fn explore_suite_merge(dirs: &[PathBuf]) -> Result<ExitCode> {
    let table = crate::eval::suite_table::merge(dirs)?;
    print!("{table}");
    Ok(if table.missed_targets().is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(exit::TASK_FAILED)
    })
}

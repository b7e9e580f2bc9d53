//! The `botlab` command line: maps the arguments to a command of [`botlab::cli`] and
//! prints its error, once, if it fails.

use std::process::ExitCode;

use botlab::cli::args::{BenchKind, Cli, Command, Models};
use botlab::cli::{commands, suite};
use botlab::config::StackOverrides;
use botlab::run::sim::RunOptions;
use clap::Parser;

/// Exit status of a program whose reader went away (128 + SIGPIPE), as a C tool's.
const BROKEN_PIPE_EXIT: i32 = 141;

fn main() -> ExitCode {
    // `botlab ... | head`: once the reader has gone, printing fails; the outputs are
    // written by then, so end quietly, as a C tool killed by SIGPIPE does, not with a
    // panic (Rust ignores SIGPIPE and `println!` panics on the broken pipe).
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let message = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if message.contains("Broken pipe") {
            std::process::exit(BROKEN_PIPE_EXIT);
        }
        default_hook(info);
    }));
    let cli = Cli::parse();
    let result = match cli.command {
        None => commands::run(
            None,
            RunOptions {
                progress: true,
                ..Default::default()
            },
            None,
            Default::default(),
        ),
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
            live,
        }) => commands::run(
            scenario,
            RunOptions {
                out_dir: out,
                seed,
                stack: StackOverrides {
                    report_models: models == Models::Report,
                    mode: None,
                    particles,
                },
                progress: !quiet,
                record,
                unknown_start,
            },
            threads,
            live,
        ),
        Some(Command::Plan {
            map,
            from,
            to,
            radius,
            no_wall_cost,
        }) => commands::plan(&map, from, to, radius, no_wall_cost),
        Some(Command::ExploreSuite {
            worlds,
            seed,
            jobs,
            kind,
            size_m,
            rooms,
            shard,
            merge,
            out,
            scenario,
        }) => match merge {
            Some(dirs) => suite::explore_suite_merge(&dirs),
            None => suite::explore_suite(suite::SuiteArgs {
                worlds,
                seed,
                jobs,
                kind,
                size_m,
                rooms,
                shard,
                out,
                scenario,
            }),
        },
        Some(Command::Config { plain }) => commands::config(plain),
        Some(Command::AstarTest { dir, repeats }) => commands::astar_test(&dir, repeats),
        Some(Command::Replay(args)) => commands::replay_log(args),
        Some(Command::Robot(args)) => commands::robot(args),
        Some(Command::Bench {
            what: BenchKind::Particles,
            log,
            quick,
            threads,
        }) => commands::set_threads(threads)
            .and_then(|()| botlab::eval::particle_bench::bench_particles(&log, quick))
            .map(|()| ExitCode::SUCCESS),
        Some(Command::View { dir, addr }) => commands::view_dir(&dir, addr),
        Some(Command::Relations {
            trajectory,
            relations,
            time_offset,
        }) => commands::relations(&trajectory, &relations, time_offset),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

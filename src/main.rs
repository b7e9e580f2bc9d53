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
        /// Scenario file (default: the embedded scenarios/looper.ron).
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
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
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
        ),
        Some(Command::Run {
            scenario,
            out,
            seed,
            particles,
            threads,
            models,
            quiet,
        }) => run(
            scenario,
            RunOptions {
                out_dir: out,
                seed,
                particles,
                report_models: models == Models::Report,
                progress: !quiet,
            },
            threads,
        ),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

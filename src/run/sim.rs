//! `botlab run`: a scenario in simulation. Builds the simulator and the stack, ticks on
//! stepped time until the task completes or the scenario's time runs out, then writes
//! the outputs (and, if asked, the run's sensor stream as a RON recording); `slam.log`
//! is written as it goes, as `replay` writes it.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use anyhow::{Context, Result};
use bevy_app::App;
use bevy_ecs::schedule::LogLevel;

use super::hooks::Hooks;
use super::tick_loop::{Clock, Ended, StopWhen, finish_bar, progress_bar, run_loop};
use crate::app::{StackSetup, build_app};
use crate::config::{StackConfig, StackOverrides};
use crate::core::Mode;
use crate::core::schedule::TICK_PERIOD_S;
use crate::output::files::{clear_outputs, write_outputs};
use crate::output::record::RunRecord;
use crate::output::report::{Metrics, RunFacts, Source, collect_metrics, write_metrics};
use crate::output::slam_log::SlamLog;
use crate::replay::recording::{Recording, write_recording};
use crate::run::scenario::Scenario;
use crate::sensor::Odometry;
use crate::sim::plugin::SimPlugin;
use crate::sim::simulator::Simulator;
use crate::sim::world::World as TrueWorld;

/// Command-line overrides of a scenario.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Output directory (default `out/<scenario name>`).
    pub out_dir: Option<PathBuf>,
    /// Replaces the scenario's seed.
    pub seed: Option<u64>,
    /// Overrides of the scenario's stack (particle count, model set).
    pub stack: StackOverrides,
    /// Show a progress bar.
    pub progress: bool,
    /// Write the run's sensor stream (scans, odometry, truth) to this RON recording.
    pub record: Option<PathBuf>,
    /// Do not tell the stack the start pose (global localization; localization mode).
    pub unknown_start: bool,
}

/// The stack configuration after the command-line overrides.
pub fn effective_stack(scenario: &Scenario, opts: &RunOptions) -> StackConfig {
    opts.stack.apply(scenario.stack.clone())
}

/// The setup of a scenario's stack: its configuration after the overrides, start,
/// seed, prior map and task.
pub fn scenario_setup(scenario: &Scenario, opts: &RunOptions) -> Result<StackSetup> {
    let config = effective_stack(scenario, opts);
    let start_known = scenario.start_known && !opts.unknown_start;
    if !start_known && config.mode != Mode::Localization {
        anyhow::bail!(
            "{}: an unknown start (global localization) needs stack.mode: Localization",
            scenario.name
        );
    }
    Ok(StackSetup {
        config,
        start: scenario.start,
        start_known,
        seed: opts.seed.unwrap_or(scenario.seed),
        prior_map: scenario
            .prior_grid()
            .map_err(anyhow::Error::msg)
            .context("loading the prior map")?,
        task: Some(scenario.task.clone()),
    })
}

/// Builds the app for a scenario (simulator source), as `botlab run` does.
pub fn build_scenario_app(
    scenario: &Scenario,
    opts: &RunOptions,
    ambiguity: LogLevel,
) -> Result<App> {
    let setup = scenario_setup(scenario, opts)?;
    let grid = scenario
        .world_grid()
        .map_err(anyhow::Error::msg)
        .context("loading the world")?;
    let sim = Simulator::new(
        TrueWorld::from_grid(grid),
        scenario.start,
        scenario.robot,
        scenario.odometry_noise,
        scenario.lidar,
        setup.seed,
    )
    .and_then(|sim| sim.with_faults(scenario.faults.clone()))
    .map_err(anyhow::Error::msg)
    .context("setting up the simulator")?;
    Ok(build_app(&setup, SimPlugin::new(sim), ambiguity))
}

/// Runs a scenario and writes its outputs; returns the metrics.
pub fn run_scenario(scenario: &Scenario, opts: &RunOptions) -> Result<Metrics> {
    run_scenario_until(scenario, opts, None)
}

/// [`run_scenario`], stopping after the tick in progress when `stop` is raised (a signal
/// handler's): the outputs so far are written, `partial` in the metrics. The output
/// folder's files of an earlier run are removed first ([`clear_outputs`]).
pub fn run_scenario_until(
    scenario: &Scenario,
    opts: &RunOptions,
    stop: Option<&AtomicBool>,
) -> Result<Metrics> {
    run_scenario_with(scenario, opts, stop, &mut Hooks::default())
}

/// [`run_scenario_until`] with `hooks`: observers hear every tick (and may steer the run between
/// ticks), and the pace, if any, spaces the ticks on the wall clock.
pub fn run_scenario_with(
    scenario: &Scenario,
    opts: &RunOptions,
    stop: Option<&AtomicBool>,
    hooks: &mut Hooks,
) -> Result<Metrics> {
    let out_dir = opts
        .out_dir
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&scenario.name));
    let mut app = build_scenario_app(scenario, opts, LogLevel::Warn)?;
    clear_outputs(&out_dir)?;
    let max_ticks = (scenario.duration_s / TICK_PERIOD_S).round() as u64;
    if opts.record.is_some() {
        app.world_mut().resource_mut::<RunRecord>().keep_scans = true;
    }
    let bar = progress_bar(opts.progress, &scenario.name, max_ticks);
    let pace = hooks.pace.clone();
    let stop = StopWhen {
        max_ticks: Some(max_ticks),
        task_done: !hooks.keep_running,
        flag: stop,
        pace: pace.as_deref(),
        ..Default::default()
    };
    let mut slam_log = SlamLog::create(&out_dir.join("slam.log"))?;
    let report = run_loop(&mut app, Clock::Stepped, &stop, |app, t| {
        if let Some(b) = &bar
            && t.ticks % 10 == 0
        {
            b.set_position(t.ticks);
        }
        slam_log.after_tick(app);
        hooks.after_tick(app, t)
    });
    finish_bar(bar, report.ticks);
    let seed = opts.seed.unwrap_or(scenario.seed);
    let config = effective_stack(scenario, opts);
    let facts = RunFacts {
        start: scenario.start,
        robot_radius_m: scenario.robot.robot_radius_m,
        wall_time_s: report.wall_time_s,
        longest_tick_ms: report.longest_tick_s * 1e3,
        with_faults: !scenario.faults.is_empty(),
        reference: "the simulator's truth".into(),
        partial: report.ended == Ended::Stopped,
        ..RunFacts::stepped(
            scenario.name.clone(),
            Source::Simulator,
            seed,
            config.mode,
            report.ticks,
        )
    };
    let metrics = collect_metrics(&app, &facts);
    if let Some(path) = &opts.record {
        let r = app.world().resource::<RunRecord>();
        let odometry = r
            .odometry
            .iter()
            .map(|p| Odometry {
                time_s: p.t,
                pose: p.pose,
            })
            .collect();
        let mut rec = Recording::from_streams(
            scenario.name.clone(),
            scenario.start,
            seed,
            r.scans.clone(),
            odometry,
            r.truth.clone(),
        );
        rec.stack = Some(config);
        write_recording(path, &rec)?;
    }
    write_outputs(&app, &out_dir)
        .with_context(|| format!("writing outputs to {}", out_dir.display()))?;
    write_metrics(&metrics, &out_dir)?;
    slam_log.finish(&app)?;
    hooks.finished(&mut app, &report);
    Ok(metrics)
}

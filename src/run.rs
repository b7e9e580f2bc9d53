//! Running a scenario end to end: build the simulator and the app, tick until the task
//! completes or the time runs out, then write the outputs.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use bevy_app::App;
use bevy_ecs::schedule::LogLevel;
use serde::Serialize;

use crate::app::{CurrentScan, StackSetup, build_app, step};
use crate::config::{FilterConfig, StackConfig};
use crate::control::plugin::{Mission, MissionStatus};
use crate::exploration::plugin::Exploration;
use crate::exploration::{ExplorationState, Explorer};
use crate::geometry::Pose2;
use crate::geometry::{StampedPose, interpolate_track};
use crate::localization::plugin::{FilterHealth, ParticleSet};
use crate::mapping::OccupancyGrid;
use crate::mapping::plugin::OccupancyMap;
use crate::output::coverage::{explored_fraction, reachable_area};
use crate::output::localization::{LocalizationMetrics, summarize, write_localization_csv};
use crate::output::metrics::error_stats;
use crate::output::record::RunRecord;
use crate::output::render::{
    FRONTIER_COLOR, LOST_POSE_COLOR, MapImage, ODOMETRY_COLOR, PARTICLE_COLOR, PATH_COLOR,
    SLAM_POSE_COLOR, TRUE_POSE_COLOR,
};
use crate::output::tum::write_tum;
use crate::planning::plugin::PathPlan;
use crate::scenario::{Scenario, Task};
use crate::schedule::TICK_PERIOD_S;
use crate::sim::faults::FaultStats;
use crate::sim::plugin::{SimPlugin, SimState};
use crate::sim::simulator::Simulator;
use crate::sim::world::World as TrueWorld;

/// Command-line overrides of a scenario.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Output directory (default `out/<scenario name>`).
    pub out_dir: Option<PathBuf>,
    /// Replaces the scenario's seed.
    pub seed: Option<u64>,
    /// Replaces the particle count.
    pub particles: Option<usize>,
    /// Use the report's models instead of the defaults.
    pub report_models: bool,
    /// Show a progress bar.
    pub progress: bool,
    /// Write the run's sensor stream (scans, odometry, truth) to this RON recording.
    pub record: Option<PathBuf>,
    /// Do not tell the stack the start pose (global localization; localization mode).
    pub unknown_start: bool,
}

/// The figures of a run, written to `metrics.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Metrics {
    /// Scenario name.
    pub scenario: String,
    /// Seed used.
    pub seed: u64,
    /// Particle count.
    pub particles: usize,
    /// Mean SLAM position error against the truth at each scan, m.
    pub pose_error_mean_m: f64,
    /// Largest SLAM position error, m.
    pub pose_error_max_m: f64,
    /// Standard deviation of the SLAM position error, m.
    pub pose_error_std_m: f64,
    /// Mean SLAM heading error, degrees.
    pub heading_error_mean_deg: f64,
    /// Mean dead-reckoning position error at the same times, m.
    pub odometry_error_mean_m: f64,
    /// Largest dead-reckoning position error, m.
    pub odometry_error_max_m: f64,
    /// Ticks run.
    pub steps: u64,
    /// Simulated time, s.
    pub sim_time_s: f64,
    /// Wall-clock time of the run (not of the output writing), s.
    pub wall_time_s: f64,
    /// Scans processed.
    pub scans: u64,
    /// Scans skipped (several in one tick).
    pub scans_skipped: u64,
    /// Collision episodes of the simulated robot.
    pub collisions: u64,
    /// The task's end state.
    pub mission_status: MissionStatus,
    /// Waypoints reached of those given.
    pub waypoints_reached: usize,
    /// Waypoints given.
    pub waypoints_total: usize,
    /// Exploration only: the share of the true world's reachable free area the map
    /// knows to be free.
    pub explored_fraction: Option<f64>,
    /// Exploration only: distance from the true final position to the start, m.
    pub home_error_m: Option<f64>,
    /// Exploration only: the explorer's final state.
    pub exploration_state: Option<ExplorationState>,
    /// Exploration only: frontier targets driven to.
    pub frontier_targets: Option<u32>,
    /// Paths planned (first plans and replans).
    pub plans: u64,
    /// The filter's confidence: convergence, lost episodes, injection, particle counts.
    pub localization: LocalizationMetrics,
    /// What the simulator's faults did (None without faults).
    pub faults: Option<FaultStats>,
}

/// The stack configuration after the command-line overrides.
pub fn effective_stack(scenario: &Scenario, opts: &RunOptions) -> StackConfig {
    let mut stack = scenario.stack.clone();
    if opts.report_models {
        let particles = stack.filter.particles;
        stack.filter = FilterConfig {
            particles,
            ..FilterConfig::report()
        };
    }
    if let Some(n) = opts.particles {
        stack.filter.particles = n;
    }
    stack
}

/// Builds the app for a scenario (simulator source), as `botlab run` does.
pub fn build_scenario_app(
    scenario: &Scenario,
    opts: &RunOptions,
    ambiguity: LogLevel,
) -> Result<App> {
    let seed = opts.seed.unwrap_or(scenario.seed);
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
        seed,
    )
    .and_then(|sim| sim.with_faults(scenario.faults.clone()))
    .map_err(anyhow::Error::msg)
    .context("setting up the simulator")?;
    let config = effective_stack(scenario, opts);
    let start_known = scenario.start_known && !opts.unknown_start;
    if !start_known && config.mode != crate::app::Mode::Localization {
        anyhow::bail!(
            "{}: an unknown start (global localization) needs stack.mode: Localization",
            scenario.name
        );
    }
    let setup = StackSetup {
        config,
        start: scenario.start,
        start_known,
        seed,
        prior_map: scenario
            .prior_grid()
            .map_err(anyhow::Error::msg)
            .context("loading the prior map")?,
    };
    let mut app = build_app(setup, SimPlugin::new(sim), ambiguity);
    app.world_mut()
        .insert_resource(Mission::new(scenario.task.waypoints(&scenario.start)));
    if scenario.task == Task::Explore {
        app.world_mut()
            .insert_resource(Exploration(Some(Explorer::new(scenario.start))));
    }
    Ok(app)
}

/// Ticks the app until the mission ends (plus one second to settle) or `duration_s`.
pub fn tick_until_done(app: &mut App, duration_s: f64, mut on_tick: impl FnMut(u64)) -> u64 {
    let max_ticks = (duration_s / TICK_PERIOD_S).round() as u64;
    let mut settle = None;
    let mut ticks = 0;
    while ticks < max_ticks {
        step(app);
        ticks += 1;
        on_tick(ticks);
        if task_finished(app) {
            let left = settle.get_or_insert(10u32);
            if *left == 0 {
                break;
            }
            *left -= 1;
        }
    }
    ticks
}

/// True when the task is over: exploration completed or failed, or (for waypoint
/// tasks) the mission is no longer running.
pub fn task_finished(app: &App) -> bool {
    match app.world().resource::<Exploration>().state() {
        Some(state) => matches!(
            state,
            ExplorationState::Completed | ExplorationState::Failed
        ),
        None => app.world().resource::<Mission>().status != MissionStatus::Running,
    }
}

/// Interpolates `track` at the times of `at` (skipping times outside it).
pub fn resample_track(track: &[StampedPose], at: &[StampedPose]) -> Vec<StampedPose> {
    at.iter()
        .filter_map(|p| interpolate_track(track, p.t).map(|pose| StampedPose { t: p.t, pose }))
        .collect()
}

/// Runs a scenario and writes its outputs; returns the metrics.
pub fn run_scenario(scenario: &Scenario, opts: &RunOptions) -> Result<Metrics> {
    let out_dir = opts
        .out_dir
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&scenario.name));
    let mut app = build_scenario_app(scenario, opts, LogLevel::Warn)?;
    let max_ticks = (scenario.duration_s / TICK_PERIOD_S).round() as u64;
    let bar = opts.progress.then(|| {
        let b = indicatif::ProgressBar::new(max_ticks);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{prefix} [{bar:40}] {pos}/{len} ticks ({elapsed})",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        b.set_prefix(scenario.name.clone());
        b
    });
    if opts.record.is_some() {
        app.world_mut().resource_mut::<RunRecord>().keep_scans = true;
    }
    let started = Instant::now();
    let ticks = tick_until_done(&mut app, scenario.duration_s, |t| {
        if let Some(b) = &bar
            && t % 10 == 0
        {
            b.set_position(t);
        }
    });
    let wall = started.elapsed().as_secs_f64();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let metrics = collect_metrics(&app, scenario, opts, ticks, wall);
    if let Some(path) = &opts.record {
        let r = app.world().resource::<RunRecord>();
        let mut rec = crate::replay::recording::Recording::from_streams(
            scenario.name.clone(),
            scenario.start,
            opts.seed.unwrap_or(scenario.seed),
            r.scans.clone(),
            r.odometry
                .iter()
                .map(|p| crate::sensor::Odometry {
                    time_s: p.t,
                    pose: p.pose,
                })
                .collect(),
            r.truth.clone(),
        );
        rec.stack = Some(effective_stack(scenario, opts));
        crate::replay::recording::write_recording(path, &rec)?;
    }
    write_outputs(&app, &out_dir)
        .with_context(|| format!("writing outputs to {}", out_dir.display()))?;
    std::fs::write(
        out_dir.join("metrics.json"),
        serde_json::to_string_pretty(&metrics)? + "\n",
    )
    .with_context(|| format!("writing {}", out_dir.join("metrics.json").display()))?;
    Ok(metrics)
}

/// The figures of a finished run.
pub fn collect_metrics(
    app: &App,
    scenario: &Scenario,
    opts: &RunOptions,
    ticks: u64,
    wall_time_s: f64,
) -> Metrics {
    let w = app.world();
    let record = w.resource::<RunRecord>();
    let slam = error_stats(&record.estimates, &record.truth);
    let odom = error_stats(
        &resample_track(&record.odometry, &record.estimates),
        &record.truth,
    );
    let mission = w.resource::<Mission>();
    let explorer = w.resource::<Exploration>().0.as_ref();
    let world_grid = w
        .get_resource::<SimState>()
        .map(|s| s.sim.world().grid.clone())
        .unwrap_or_else(|| OccupancyGrid::new(w.resource::<OccupancyMap>().grid.geometry));
    Metrics {
        scenario: scenario.name.clone(),
        seed: opts.seed.unwrap_or(scenario.seed),
        particles: w.resource::<ParticleSet>().0.len(),
        pose_error_mean_m: slam.mean_m,
        pose_error_max_m: slam.max_m,
        pose_error_std_m: slam.std_m,
        heading_error_mean_deg: slam.heading_mean_deg,
        odometry_error_mean_m: odom.mean_m,
        odometry_error_max_m: odom.max_m,
        steps: ticks,
        sim_time_s: ticks as f64 * TICK_PERIOD_S,
        wall_time_s,
        scans: record.estimates.len() as u64,
        scans_skipped: w.resource::<CurrentScan>().skipped_total,
        collisions: w
            .get_resource::<SimState>()
            .map_or(0, |s| s.sim.collision_count()),
        mission_status: mission.status,
        waypoints_reached: mission.index.min(mission.waypoints.len()),
        waypoints_total: mission.waypoints.len(),
        explored_fraction: explorer.map(|_| {
            let reach = reachable_area(&world_grid, &scenario.start, scenario.robot.robot_radius_m);
            explored_fraction(&world_grid, &reach, &w.resource::<OccupancyMap>().grid)
        }),
        home_error_m: explorer
            .and_then(|_| record.truth.last())
            .map(|p| p.pose.distance(&scenario.start)),
        exploration_state: explorer.map(|e| e.state),
        frontier_targets: explorer.map(|e| e.targets_chosen),
        plans: w.resource::<PathPlan>().plans,
        localization: summarize(
            w.resource::<FilterHealth>(),
            &record.quality,
            &record.estimates,
            &record.truth,
        ),
        faults: w
            .get_resource::<SimState>()
            .filter(|_| !scenario.faults.is_empty())
            .map(|s| s.sim.fault_stats().clone()),
    }
}

/// Writes the trajectories, maps and picture of a finished run into `dir`.
pub fn write_outputs(app: &App, dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    let w = app.world();
    let record = w.resource::<RunRecord>();
    let map = &w.resource::<OccupancyMap>().grid;
    write_tum(&dir.join("slam.tum"), &record.estimates)?;
    write_tum(
        &dir.join("truth.tum"),
        &resample_track(&record.truth, &record.estimates),
    )?;
    write_tum(
        &dir.join("odometry.tum"),
        &resample_track(&record.odometry, &record.estimates),
    )?;
    write_localization_csv(
        &dir.join("localization.csv"),
        &record.quality,
        &record.estimates,
        &record.truth,
    )?;
    crate::mapping::map_file::write_map(map, &dir.join("map.map"))?;
    crate::mapping::ros_map::write_pgm_yaml(map, &dir.join("map.pgm"), &dir.join("map.yaml"))?;
    let mut img = MapImage::new(map, 3);
    let poses = |t: &[StampedPose]| t.iter().map(|p| p.pose).collect::<Vec<_>>();
    img.draw_track(&poses(&record.truth), TRUE_POSE_COLOR);
    img.draw_track(&poses(&record.odometry), ODOMETRY_COLOR);
    img.draw_track(&poses(&record.estimates), SLAM_POSE_COLOR);
    // Estimates made while searching or lost, over the track.
    let doubtful: Vec<(f64, f64)> = record
        .quality
        .iter()
        .filter(|q| q.state != crate::app::LocalizationState::Tracking)
        .filter_map(|q| {
            let i = record.estimates.partition_point(|e| e.t < q.time_s);
            record.estimates.get(i).map(|e| (e.pose.x, e.pose.y))
        })
        .collect();
    img.draw_points(&doubtful, LOST_POSE_COLOR, 1);
    let particles = &w.resource::<ParticleSet>().0;
    let pts: Vec<(f64, f64)> = (0..particles.len())
        .map(|i| (particles.x[i], particles.y[i]))
        .collect();
    img.draw_points(&pts, PARTICLE_COLOR, 0);
    if let Some(e) = &w.resource::<Exploration>().0 {
        let cells: Vec<_> = e
            .frontiers
            .iter()
            .flat_map(|f| f.cells.iter().copied())
            .collect();
        img.draw_cells(&cells, FRONTIER_COLOR);
    }
    let path: Vec<Pose2> = w
        .resource::<PathPlan>()
        .path
        .iter()
        .map(|&(x, y)| Pose2::new(x, y, 0.0))
        .collect();
    img.draw_track(&path, PATH_COLOR);
    img.save_png(&dir.join("map.png"))?;
    Ok(())
}

//! The files of a finished run: trajectories (TUM), the map (course `.map`, ROS
//! PGM/YAML, a PNG picture), `localization.csv`; `slam.log` is written as the run goes
//! (`slam_log`).

use std::path::Path;

use anyhow::{Context, Result};
use bevy_app::App;

use super::localization_csv::write_localization_csv;
use super::record::RunRecord;
use super::render::{
    FRONTIER_COLOR, GIVEN_UP_COLOR, LOST_POSE_COLOR, MapImage, ODOMETRY_COLOR, PARTICLE_COLOR,
    PATH_COLOR, SLAM_POSE_COLOR, TRUE_POSE_COLOR,
};
use super::report::resample_track;
use super::tum::write_tum;
use crate::core::LocalizationState;
use crate::exploration::plugin::Exploration;
use crate::geometry::{Pose2, StampedPose};
use crate::localization::particles::Particles;
use crate::localization::plugin::ParticleSet;
use crate::mapping::plugin::OccupancyMap;
use crate::planning::plugin::PathPlan;

/// The particles of the app (none in mapping mode).
fn particles(app: &App) -> Particles {
    app.world()
        .get_resource::<ParticleSet>()
        .map(|p| p.0.clone())
        .unwrap_or_default()
}

/// Every file a run writes into its output folder (`write_outputs`, `write_metrics`,
/// `slam_log::SlamLog`).
pub const OUTPUT_FILES: [&str; 10] = [
    "slam.tum",
    "truth.tum",
    "odometry.tum",
    "localization.csv",
    "map.map",
    "map.pgm",
    "map.yaml",
    "map.png",
    "metrics.json",
    "slam.log",
];

/// Removes from `dir` the files of [`OUTPUT_FILES`] a previous run left there, so that
/// whatever the folder holds after this run (ended, interrupted or failed) is this run's.
/// Other files are left alone. Called by every driver before it runs.
pub fn clear_outputs(dir: &Path) -> Result<()> {
    for name in OUTPUT_FILES {
        let p = dir.join(name);
        match std::fs::remove_file(&p) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(e).with_context(|| format!("removing the stale {}", p.display()));
            }
            _ => {}
        }
    }
    Ok(())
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
        .filter(|q| q.state != LocalizationState::Tracking)
        .filter_map(|q| {
            let i = record.estimates.partition_point(|e| e.t < q.time_s);
            record.estimates.get(i).map(|e| (e.pose.x, e.pose.y))
        })
        .collect();
    img.draw_points(&doubtful, LOST_POSE_COLOR, 1);
    let particles = &particles(app);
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
        // Given up although reachable: the reason the run did not end `Completed`.
        let given_up: Vec<(f64, f64)> = (e.given_up.iter())
            .filter(|f| f.reachable)
            .map(|f| f.centroid)
            .collect();
        img.draw_points(&given_up, GIVEN_UP_COLOR, 3);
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

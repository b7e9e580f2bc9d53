//! What the map's requests do, without ECS: the rules of a mode switch between ticks
//! (*Localization Mode* and *Mapping Mode*, as the MBot Web App has them) and *Save*
//! (the map as it is now into the run's output folder). The observer applies them.
//!
//! A switch only changes the `Mode` resource: the plugins read it every tick
//! (`update_map` inserts scans unless localizing; the filter's recovery and state
//! machine run only when localizing), so SLAM -> Localization keeps the map and stops
//! its updates, and Localization -> SLAM resumes them from the filter's pose.

use std::path::{Path, PathBuf};

use crate::core::{LocalizationState, Mode};
use crate::mapping::OccupancyGrid;
use crate::mapping::map_file::write_map;
use crate::mapping::ros_map::write_pgm_yaml;

/// The folder under the run's outputs that *Save* writes into (each save replaces the
/// last, as the robot keeps one saved map).
pub const SAVED_DIR: &str = "saved_map";

/// Whether the stack may go from `from` to `to` now (`state`: the filter's
/// Searching / Tracking / Lost): what is done, or why it is refused.
pub fn switch_mode(from: Mode, to: Mode, state: LocalizationState) -> Result<String, String> {
    match (from, to) {
        (a, b) if a == b => Ok(format!("already in {}", mode_words(a))),
        (Mode::Mapping, _) => Err("mapping from known poses has no particle filter to \
             localize with (start botlab in SLAM or localization mode)"
            .into()),
        (_, Mode::Mapping) => Err("mapping from known poses needs a source of true poses \
             (a log's --poses channel): start botlab with --mode mapping"
            .into()),
        (Mode::Localization, Mode::Slam) if state != LocalizationState::Tracking => Err(format!(
            "the filter is {state:?}: mapping from a pose it is not sure of would \
                 spoil the map; switch once it is Tracking"
        )),
        (_, Mode::Localization) => Ok(
            "localization mode: localizing on the map as it is; the map is no longer updated"
                .into(),
        ),
        (_, Mode::Slam) => Ok("mapping mode (SLAM): the map is updated from here on".into()),
    }
}

fn mode_words(m: Mode) -> &'static str {
    match m {
        Mode::Slam => "mapping mode (SLAM)",
        Mode::Localization => "localization mode",
        Mode::Mapping => "mapping from known poses",
    }
}

/// Where *Save* writes for a run whose outputs go to `out_dir`.
pub fn saved_dir(out_dir: &Path) -> PathBuf {
    let d = out_dir.join(SAVED_DIR);
    std::path::absolute(&d).unwrap_or(d)
}

/// Writes `grid` as `map.map`, `map.pgm` and `map.yaml` into [`saved_dir`]; says where.
pub fn save_map(grid: &OccupancyGrid, out_dir: &Path) -> Result<String, String> {
    let dir = saved_dir(out_dir);
    let fail = |e: &dyn std::fmt::Display| format!("saving the map in {}: {e}", dir.display());
    std::fs::create_dir_all(&dir).map_err(|e| fail(&e))?;
    write_map(grid, &dir.join("map.map")).map_err(|e| fail(&e))?;
    write_pgm_yaml(grid, &dir.join("map.pgm"), &dir.join("map.yaml")).map_err(|e| fail(&e))?;
    Ok(format!(
        "map saved in {}: map.map, map.pgm, map.yaml",
        dir.display()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::GridGeometry;

    #[test]
    fn slam_and_localization_switch_both_ways_and_mapping_is_refused() {
        use LocalizationState::{Lost, Searching, Tracking};
        assert!(switch_mode(Mode::Slam, Mode::Localization, Tracking).is_ok());
        assert!(switch_mode(Mode::Slam, Mode::Localization, Lost).is_ok());
        assert!(switch_mode(Mode::Localization, Mode::Slam, Tracking).is_ok());
        let unsure = switch_mode(Mode::Localization, Mode::Slam, Searching).unwrap_err();
        assert!(unsure.contains("Searching"), "{unsure}");
        assert!(switch_mode(Mode::Localization, Mode::Slam, Lost).is_err());
        let to = switch_mode(Mode::Slam, Mode::Mapping, Tracking).unwrap_err();
        assert!(to.contains("true poses"), "{to}");
        assert!(switch_mode(Mode::Mapping, Mode::Slam, Tracking).is_err());
        assert!(switch_mode(Mode::Mapping, Mode::Localization, Tracking).is_err());
        let same = switch_mode(Mode::Localization, Mode::Localization, Searching).unwrap();
        assert!(same.starts_with("already"), "{same}");
    }

    #[test]
    fn a_saved_map_reads_back() {
        let dir = std::env::temp_dir().join(format!("botlab-save-{}", std::process::id()));
        let geometry = GridGeometry {
            origin_x: -0.5,
            origin_y: -0.25,
            width: 4,
            height: 2,
            meters_per_cell: 0.25,
        };
        let grid = OccupancyGrid {
            geometry,
            cells: vec![0, 100, -100, 0, 50, -50, 0, 127],
        };
        let said = save_map(&grid, &dir).unwrap();
        assert!(said.contains(SAVED_DIR), "{said}");
        let back = crate::mapping::map_io::read_any_map(&saved_dir(&dir).join("map.map")).unwrap();
        assert_eq!(back.geometry.width, 4);
        assert_eq!(back.cells.len(), 8);
        let ros =
            crate::mapping::ros_map::read_pgm_yaml(&saved_dir(&dir).join("map.yaml")).unwrap();
        assert_eq!(ros.geometry.height, 2);
        // A folder that cannot be made is an error that says where.
        let file = dir.join("a_file");
        std::fs::write(&file, "x").unwrap();
        assert!(
            save_map(&grid, &file)
                .unwrap_err()
                .contains("saving the map")
        );
    }
}

//! Reading a map whatever its format, wherever a map is read (`plan`, `--map`, a
//! scenario's `world` and `prior_map`): the course's `.map` text, or a ROS `map_server`
//! map (its YAML, which names the PGM). The format is told by the content: a YAML has
//! an `image:` key, a `.map` starts with its five-number header, a PGM with `P5`/`P2`.

use std::path::Path;

use super::grid::OccupancyGrid;
use super::map_file::parse_map_bytes;
use super::ros_map::read_pgm_yaml;

/// Reads the map at `path` (course `.map`, or ROS YAML + PGM); the error names the file
/// and says what it expected.
pub fn read_any_map(path: &Path) -> Result<OccupancyGrid, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let name = path.display().to_string();
    match MapFormat::of(&bytes) {
        MapFormat::RosYaml => read_pgm_yaml(path).map_err(|e| e.to_string()),
        MapFormat::Pgm => Err(format!(
            "{name}: a PGM image alone has no resolution or origin: give the map_server YAML that names it"
        )),
        MapFormat::CourseMap => parse_map_bytes(&bytes, &name).map_err(|e| e.to_string()),
    }
}

/// The map formats botlab reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MapFormat {
    /// The course's `.map` text.
    CourseMap,
    /// A ROS `map_server` YAML.
    RosYaml,
    /// A PGM image (not readable alone).
    Pgm,
}

impl MapFormat {
    /// Tells the format from the first bytes: `P5`/`P2` is a PGM; a line starting with
    /// `image:` among the first 4 KiB is a YAML; anything else is read as a `.map` (whose
    /// parser names what is wrong with it).
    pub fn of(bytes: &[u8]) -> Self {
        if bytes.starts_with(b"P5") || bytes.starts_with(b"P2") {
            return Self::Pgm;
        }
        let head = &bytes[..bytes.len().min(4096)];
        let is_yaml = String::from_utf8_lossy(head)
            .lines()
            .any(|l| l.trim_start().starts_with("image:"));
        if is_yaml {
            Self::RosYaml
        } else {
            Self::CourseMap
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::grid::{Cell, GridGeometry};
    use crate::mapping::map_file::write_map;
    use crate::mapping::ros_map::write_pgm_yaml;

    fn tiny() -> OccupancyGrid {
        let mut g = OccupancyGrid::new(GridGeometry {
            origin_x: -0.1,
            origin_y: -0.1,
            width: 4,
            height: 4,
            meters_per_cell: 0.05,
        });
        g.set(Cell::new(1, 2), 100);
        g.set(Cell::new(2, 2), -100);
        g
    }

    #[test]
    fn reads_course_maps_and_ros_maps_by_content() {
        let dir = std::env::temp_dir().join(format!("botlab_map_io_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let g = tiny();
        write_map(&g, &dir.join("m.map")).unwrap();
        write_pgm_yaml(&g, &dir.join("m.pgm"), &dir.join("m.yaml")).unwrap();
        let from_map = read_any_map(&dir.join("m.map")).unwrap();
        let from_yaml = read_any_map(&dir.join("m.yaml")).unwrap();
        assert_eq!(from_map.geometry, g.geometry);
        assert_eq!(from_yaml.geometry, g.geometry);
        // The ROS map is trinary: occupied, free and unknown cells survive as such.
        assert!(from_yaml.cells[g.geometry.index(Cell::new(1, 2)).unwrap()] > 0);
        assert!(from_yaml.cells[g.geometry.index(Cell::new(2, 2)).unwrap()] < 0);
        let e = read_any_map(&dir.join("m.pgm")).unwrap_err();
        assert!(e.contains("m.pgm") && e.contains("YAML"), "{e}");
        let e = read_any_map(&dir.join("missing.map")).unwrap_err();
        assert!(e.contains("missing.map"), "{e}");
        assert_eq!(e.matches("os error").count(), 1, "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

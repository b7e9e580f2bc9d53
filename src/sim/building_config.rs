//! The parameters of a generated building (`building_gen`), as a scenario's
//! `world: Generated((kind: Building, building: (...)))` gives them, and their checks.

use serde::{Deserialize, Serialize};

use crate::core::config_file::{require_non_negative, require_positive};

/// Partitions between rooms are 1 to this many cells thick.
pub(crate) const MAX_PARTITION_CELLS: i32 = 2;

/// How much wider than drawn a door may come out on cells of `res` m in a building
/// turned by `turn_rad`: its pieces' cells reach up to `res (|cos| + |sin|) / 2` past the
/// pieces' ends, and the nearest cells inside them may start as far again in.
pub(crate) fn door_slack_m(res: f64, turn_rad: f64) -> f64 {
    let (s, c) = turn_rad.sin_cos();
    2.0 * res * (c.abs() + s.abs())
}

/// A building's parameters (`ArenaConfig::building`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BuildingConfig {
    /// Largest ratio of the longer side to the shorter. Default 1.5.
    pub max_aspect: f64,
    /// Largest turn of the building from the world's axes, either way, degrees.
    /// Default 45 (every heading a building can have to a robot's start).
    pub max_turn_deg: f64,
    /// Shortest free side of a room, m. Default 1.5.
    pub min_room_m: f64,
    /// A region longer than this is always split, m. Default 5.
    pub max_room_m: f64,
    /// Chance that a region short enough to be a room is split anyway (when it holds
    /// two rooms). Default 0.5.
    pub split_probability: f64,
    /// Narrowest door (free width), m. Default 0.45 (the MBot is about 0.2 m across).
    pub min_door_m: f64,
    /// Widest door (free width), m. Default 0.8.
    pub max_door_m: f64,
    /// Chance of a second door in a partition. Default 0.3.
    pub two_door_probability: f64,
    /// Free wall kept between a door and its partition's ends or a partition meeting
    /// it, m. Default 0.25.
    pub door_end_gap_m: f64,
    /// Most posts per room. Default 3.
    pub max_posts_per_room: usize,
    /// Thinnest post (diameter), m. Default 0.03 (a chair leg).
    pub min_post_m: f64,
    /// Thickest post (diameter), m. Default 0.15 (a bin).
    pub max_post_m: f64,
    /// Most free-standing partitions per room. Default 1.
    pub max_free_partitions_per_room: usize,
    /// Shortest free-standing partition, m. Default 0.4.
    pub min_free_partition_m: f64,
    /// Longest free-standing partition, m. Default 1.5.
    pub max_free_partition_m: f64,
    /// Free space kept between items, and between an item and a room's walls, m.
    /// Default 0.45 (a door's width, so no item closes a passage).
    pub item_gap_m: f64,
    /// Free space kept between an item and a door's opening or the start, m. Default
    /// 0.5.
    pub door_clear_m: f64,
}

impl Default for BuildingConfig {
    fn default() -> Self {
        Self {
            max_aspect: 1.5,
            max_turn_deg: 45.0,
            min_room_m: 1.5,
            max_room_m: 5.0,
            split_probability: 0.5,
            min_door_m: 0.45,
            max_door_m: 0.8,
            two_door_probability: 0.3,
            door_end_gap_m: 0.25,
            max_posts_per_room: 3,
            min_post_m: 0.03,
            max_post_m: 0.15,
            max_free_partitions_per_room: 1,
            min_free_partition_m: 0.4,
            max_free_partition_m: 1.5,
            item_gap_m: 0.45,
            door_clear_m: 0.5,
        }
    }
}

impl BuildingConfig {
    /// Checks the values for a building of longer side `size_m` on cells of
    /// `meters_per_cell`; the error names the field (`ArenaConfig::validate` checks
    /// `size_m` and `meters_per_cell` first, and prefixes the rest with `building.`).
    pub fn validate(&self, size_m: f64, meters_per_cell: f64) -> Result<(), String> {
        // The building's size and cells (`ArenaConfig`'s fields) first, so that the
        // bounds below are on numbers.
        require_positive(&[("size_m", size_m), ("meters_per_cell", meters_per_cell)])?;
        if size_m / meters_per_cell > 2000.0 {
            return Err("size_m / meters_per_cell must be at most 2000 cells".into());
        }
        require_positive(&[
            ("min_room_m", self.min_room_m),
            ("min_door_m", self.min_door_m),
            ("min_post_m", self.min_post_m),
            ("min_free_partition_m", self.min_free_partition_m),
            ("item_gap_m", self.item_gap_m),
        ])?;
        require_non_negative(&[
            ("max_turn_deg", self.max_turn_deg),
            ("door_end_gap_m", self.door_end_gap_m),
            ("door_clear_m", self.door_clear_m),
        ])?;
        let pairs = [
            ("max_door_m", self.max_door_m, self.min_door_m),
            ("max_post_m", self.max_post_m, self.min_post_m),
            (
                "max_free_partition_m",
                self.max_free_partition_m,
                self.min_free_partition_m,
            ),
            ("max_aspect", self.max_aspect, 1.0),
        ];
        for (name, max, min) in pairs {
            if !(max >= min && max.is_finite()) {
                return Err(format!("{name} must be finite and at least {min}"));
            }
        }
        if self.max_turn_deg > 45.0 {
            return Err("max_turn_deg must be at most 45 (a turn of more is a smaller turn of the building on its other side)".into());
        }
        for (name, p) in [
            ("split_probability", self.split_probability),
            ("two_door_probability", self.two_door_probability),
        ] {
            if !(0.0..=1.0).contains(&p) {
                return Err(format!("{name} must be in [0, 1]"));
            }
        }
        // Drawn doors are narrowed by the slack so that their cells keep within the
        // bounds; it grows with the turn up to 45 degrees.
        let slack = door_slack_m(meters_per_cell, self.max_turn_deg.to_radians());
        if self.max_door_m - self.min_door_m < slack - 1e-9 {
            return Err(format!(
                "max_door_m must be at least min_door_m + {slack:.3} m (a door on the grid is up to that much wider than drawn)"
            ));
        }
        // A door always fits beside a partition's end: the stretch from an end to the
        // first partition meeting it is a room's side less a partition's thickness.
        let wall = f64::from(MAX_PARTITION_CELLS) * meters_per_cell;
        let door = self.max_door_m + 2.0 * (self.door_end_gap_m + meters_per_cell) + wall;
        if self.min_room_m < door {
            return Err(format!(
                "min_room_m must be at least max_door_m + 2 door_end_gap_m + 4 cells ({door:.3} m)"
            ));
        }
        let split = 2.0 * self.min_room_m + wall;
        if !(self.max_room_m >= split && self.max_room_m.is_finite()) {
            return Err(format!(
                "max_room_m must be finite and at least 2 min_room_m + 2 cells ({split:.3} m)"
            ));
        }
        if self.max_posts_per_room > 50 || self.max_free_partitions_per_room > 20 {
            return Err(
                "max_posts_per_room must be at most 50 and max_free_partitions_per_room at most 20"
                    .into(),
            );
        }
        if size_m / self.max_aspect < self.min_room_m {
            return Err(format!(
                "min_room_m must be at most the building's shortest side, size_m / max_aspect ({:.3} m)",
                size_m / self.max_aspect
            ));
        }
        Ok(())
    }
}

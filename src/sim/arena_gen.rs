//! Seeded arenas for testing exploration on worlds nobody tuned the stack to (`botlab
//! explore-suite`, a scenario's `world: Generated(...)`), of two kinds: `Maze`, rooms and
//! corridors carved out of rock (below), and `Building`, a building cut into rooms by
//! partitions (`building_gen`).
//!
//! The maze: free space is carved out of solid rock, then the rock next to it becomes the walls:
//! 1. Rooms: rectangles of random size, each at a random angle (half of them axis
//!    aligned), placed without overlap (bounding circles `gap_m` apart).
//! 2. Corridors of random free width in `[min, max]_corridor_width_m` join the rooms: a
//!    minimum spanning tree over the room centres (Prim, ties by index), then `loops`
//!    more of the shortest remaining pairs, so the arena has cycles. Each corridor is
//!    straight or has one elbow; a cell is carved when its centre lies within half the
//!    width of the segment.
//! 3. `dead_ends` corridors leave a random room in a random direction and stop.
//! 4. Doorways: where a corridor leaves a room it may pass a wall slab 1-2 cells
//!    thick with an opening of `2 clearance_m + U(door_margin_min_m, door_margin_max_m)`:
//!    only slightly wider than the planner's clearance.
//! 5. Boxes (rotated rectangles) inside rooms, `box_gap_m` from the room's sides and
//!    from each other, and away from the start.
//! 6. Walls: an uncarved cell is a wall when a carved cell lies within its wall
//!    thickness (Chebyshev distance, in cells); the thickness is 1, 2 or 3 cells, drawn
//!    per square metre. Rock farther from free space stays outside the world (free,
//!    and out of reach behind the walls). Every carving keeps `BORDER` cells from the
//!    grid's edge, so the arena is closed.
//!
//! The start is the first room's centre at a random heading. One seed gives one arena,
//! on any machine: every draw comes from one xoshiro stream seeded with SplitMix64.

use std::f64::consts::PI;

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

use super::arena_shapes::{BORDER, Mask, Rect};
use super::building_config::BuildingConfig;
use crate::core::rng::splitmix64;
use crate::geometry::{Pose2, point_segment_distance};
use crate::mapping::log_odds::{LOG_ODDS_MAX, LOG_ODDS_MIN};
use crate::mapping::{Cell, GridGeometry, OccupancyGrid};

/// Thickest wall, cells.
const MAX_WALL_CELLS: i32 = 3;

/// Which generator draws the arena.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub enum ArenaKind {
    /// Rooms and corridors carved out of rock (this file; the fields of [`ArenaConfig`]
    /// from `rooms` on).
    #[default]
    Maze,
    /// A building cut into rooms by partitions with doors, turned, with posts and
    /// free-standing partitions (`building_gen`; the field `building`).
    Building,
}

/// What to generate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArenaConfig {
    /// The generator. Default `Maze`.
    pub kind: ArenaKind,
    /// The arena's seed. Default 1.
    pub seed: u64,
    /// `Maze`: side of the square arena, centred on the world origin, m. `Building`: the
    /// building's longer side, m (the world is as large as the turned building needs).
    /// Default 8 (the stack's 10 m map holds a maze of 8 m with room to spare).
    pub size_m: f64,
    /// Cell side, m. Default 0.05 (the course maps).
    pub meters_per_cell: f64,
    /// Rooms to place (fewer when they do not fit). Default 6.
    pub rooms: usize,
    /// Shortest room side, m. Default 1.0.
    pub min_room_m: f64,
    /// Longest room side, m. Default 2.6.
    pub max_room_m: f64,
    /// Space between the rooms' bounding circles, m. Default 0.3.
    pub gap_m: f64,
    /// Narrowest corridor (free width), m. Default 0.45.
    pub min_corridor_width_m: f64,
    /// Widest corridor (free width), m. Default 1.0.
    pub max_corridor_width_m: f64,
    /// Corridors beyond the spanning tree (cycles). Default 2.
    pub loops: usize,
    /// Corridors that lead nowhere. Default 2.
    pub dead_ends: usize,
    /// The planner's clearance (robot radius it plans with), m: doorways are this twice
    /// plus a margin. Default 0.15 (the stack's `planning.robot_radius_m`).
    pub clearance_m: f64,
    /// Smallest doorway margin over twice the clearance, m. Default 0.12: a doorway at
    /// an angle loses up to a cell on either side to the grid, and the map's walls lie
    /// a cell either way, so less would close doorways to the planner that the robot
    /// fits through.
    pub door_margin_min_m: f64,
    /// Largest doorway margin, m. Default 0.2.
    pub door_margin_max_m: f64,
    /// Chance that a corridor's end at a room gets a doorway. Default 0.6.
    pub door_probability: f64,
    /// Most boxes per room. Default 2.
    pub max_boxes_per_room: usize,
    /// Free space kept around a box (to the room's sides, other boxes, the start), m.
    /// Default 0.45 (as wide as a doorway, so a box never closes a room off).
    pub box_gap_m: f64,
    /// The building's parameters (kind `Building` only). Default: see
    /// [`BuildingConfig`].
    pub building: BuildingConfig,
}

impl Default for ArenaConfig {
    fn default() -> Self {
        Self {
            kind: ArenaKind::Maze,
            seed: 1,
            size_m: 8.0,
            meters_per_cell: 0.05,
            rooms: 6,
            min_room_m: 1.0,
            max_room_m: 2.6,
            gap_m: 0.3,
            min_corridor_width_m: 0.45,
            max_corridor_width_m: 1.0,
            loops: 2,
            dead_ends: 2,
            clearance_m: 0.15,
            door_margin_min_m: 0.12,
            door_margin_max_m: 0.2,
            door_probability: 0.6,
            max_boxes_per_room: 2,
            box_gap_m: 0.45,
            building: BuildingConfig::default(),
        }
    }
}

impl ArenaConfig {
    /// Checks the values; the error names the field. The fields of the other kind must
    /// keep their defaults (they would be silently ignored).
    pub fn validate(&self) -> Result<(), String> {
        let d = Self::default();
        match self.kind {
            ArenaKind::Maze if self.building != d.building => {
                return Err("building: only for kind: Building".into());
            }
            ArenaKind::Building => {
                if let Some(name) = self.maze_fields_changed() {
                    return Err(format!(
                        "{name}: a maze field (kind: Building takes its parameters in `building`)"
                    ));
                }
                crate::core::config_file::require_positive(&[
                    ("size_m", self.size_m),
                    ("meters_per_cell", self.meters_per_cell),
                ])?;
                if self.size_m / self.meters_per_cell > 2000.0 {
                    return Err("size_m / meters_per_cell must be at most 2000 cells".into());
                }
                return self
                    .building
                    .validate(self.size_m, self.meters_per_cell)
                    .map_err(|e| format!("building.{e}"));
            }
            ArenaKind::Maze => {}
        }
        crate::core::config_file::require_positive(&[
            ("size_m", self.size_m),
            ("meters_per_cell", self.meters_per_cell),
            ("min_room_m", self.min_room_m),
            ("min_corridor_width_m", self.min_corridor_width_m),
            ("clearance_m", self.clearance_m),
            ("box_gap_m", self.box_gap_m),
        ])?;
        crate::core::config_file::require_non_negative(&[
            ("gap_m", self.gap_m),
            ("door_margin_min_m", self.door_margin_min_m),
        ])?;
        let pairs = [
            ("max_room_m", self.max_room_m, self.min_room_m),
            (
                "max_corridor_width_m",
                self.max_corridor_width_m,
                self.min_corridor_width_m,
            ),
            (
                "door_margin_max_m",
                self.door_margin_max_m,
                self.door_margin_min_m,
            ),
        ];
        for (name, max, min) in pairs {
            if !(max >= min && max.is_finite()) {
                return Err(format!("{name} must be finite and at least its minimum"));
            }
        }
        let cells = self.size_m / self.meters_per_cell;
        if !(cells >= 40.0 && cells <= 4000.0) {
            return Err("size_m / meters_per_cell must be 40..=4000 cells".into());
        }
        if !(0.0..=1.0).contains(&self.door_probability) {
            return Err("door_probability must be in [0, 1]".into());
        }
        if self.rooms == 0 || self.rooms > 100 || self.max_boxes_per_room > 20 {
            return Err("rooms must be 1..=100 and max_boxes_per_room at most 20".into());
        }
        Ok(())
    }
}

impl ArenaConfig {
    /// The first maze field that differs from its default, if any.
    fn maze_fields_changed(&self) -> Option<&'static str> {
        let d = Self::default();
        let fields: [(&str, bool); 14] = [
            ("rooms", self.rooms != d.rooms),
            ("min_room_m", self.min_room_m != d.min_room_m),
            ("max_room_m", self.max_room_m != d.max_room_m),
            ("gap_m", self.gap_m != d.gap_m),
            (
                "min_corridor_width_m",
                self.min_corridor_width_m != d.min_corridor_width_m,
            ),
            (
                "max_corridor_width_m",
                self.max_corridor_width_m != d.max_corridor_width_m,
            ),
            ("loops", self.loops != d.loops),
            ("dead_ends", self.dead_ends != d.dead_ends),
            ("clearance_m", self.clearance_m != d.clearance_m),
            (
                "door_margin_min_m",
                self.door_margin_min_m != d.door_margin_min_m,
            ),
            (
                "door_margin_max_m",
                self.door_margin_max_m != d.door_margin_max_m,
            ),
            (
                "door_probability",
                self.door_probability != d.door_probability,
            ),
            (
                "max_boxes_per_room",
                self.max_boxes_per_room != d.max_boxes_per_room,
            ),
            ("box_gap_m", self.box_gap_m != d.box_gap_m),
        ];
        fields.iter().find(|(_, changed)| *changed).map(|(n, _)| *n)
    }
}

/// A generated arena.
#[derive(Clone, Debug)]
pub struct Arena {
    /// The world: walls at [`LOG_ODDS_MAX`], everything else free.
    pub grid: OccupancyGrid,
    /// Where the robot starts: the first room's centre.
    pub start: Pose2,
    /// The centres of the rooms placed, the start's first.
    pub rooms: Vec<(f64, f64)>,
    /// Corridors carved (spanning tree, loops, dead ends).
    pub corridors: usize,
    /// Doorways built.
    pub doors: usize,
    /// Boxes placed (maze).
    pub boxes: usize,
    /// Posts placed (building).
    pub posts: usize,
    /// Free-standing partitions placed (building).
    pub partitions: usize,
    /// The building's turn from the world's axes, rad (0 for a maze).
    pub turn_rad: f64,
}

/// Generates the arena of `cfg` (see the file header).
///
/// # Errors
/// The message of [`ArenaConfig::validate`].
pub fn generate(cfg: &ArenaConfig) -> Result<Arena, String> {
    cfg.validate()?;
    match cfg.kind {
        ArenaKind::Maze => generate_maze(cfg),
        ArenaKind::Building => {
            let b = super::building_gen::generate_building(
                cfg.seed,
                cfg.size_m,
                cfg.meters_per_cell,
                &cfg.building,
            )?;
            Ok(Arena {
                grid: b.grid,
                start: b.start,
                rooms: b.rooms,
                corridors: 0,
                doors: b.plan.doors.len(),
                boxes: 0,
                posts: b.plan.posts.len(),
                partitions: b.plan.free_partitions.len(),
                turn_rad: b.plan.turn_rad,
            })
        }
    }
}

fn generate_maze(cfg: &ArenaConfig) -> Result<Arena, String> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(splitmix64(cfg.seed ^ 0xA2E_4A));
    let res = cfg.meters_per_cell;
    let g = GridGeometry::centered(cfg.size_m, res);
    let mut carve = Mask::new(g, false);
    // Half the side that carving may use (the border and one more cell off).
    let usable = g.width as f64 * res / 2.0 - f64::from(BORDER + 1) * res;
    let mut u = |lo: f64, hi: f64| {
        if hi > lo {
            rng.random_range(lo..hi)
        } else {
            lo
        }
    };

    // 1. Rooms.
    let mut rooms: Vec<Rect> = Vec::new();
    for _ in 0..400 {
        if rooms.len() == cfg.rooms {
            break;
        }
        let half = (
            u(cfg.min_room_m, cfg.max_room_m) / 2.0,
            u(cfg.min_room_m, cfg.max_room_m) / 2.0,
        );
        let angle = if u(0.0, 1.0) < 0.5 {
            0.0
        } else {
            u(-PI / 2.0, PI / 2.0)
        };
        let r = half.0.hypot(half.1);
        if r >= usable {
            continue;
        }
        let c = (u(-usable + r, usable - r), u(-usable + r, usable - r));
        let room = Rect { c, half, angle };
        let clear = rooms
            .iter()
            .all(|o| (o.c.0 - c.0).hypot(o.c.1 - c.1) > o.radius() + r + cfg.gap_m);
        if clear {
            rooms.push(room);
        }
    }
    if rooms.is_empty() {
        return Err("no room fits: size_m too small for min_room_m".into());
    }
    for r in &rooms {
        carve.rect(r, true);
    }

    // 2. Corridors: Prim's spanning tree, then the shortest other pairs as loops.
    let dist =
        |a: usize, b: usize| (rooms[a].c.0 - rooms[b].c.0).hypot(rooms[a].c.1 - rooms[b].c.1);
    let mut edges: Vec<(usize, usize)> = Vec::new();
    let mut joined = vec![false; rooms.len()];
    joined[0] = true;
    for _ in 1..rooms.len() {
        let mut best: Option<(f64, usize, usize)> = None;
        for a in (0..rooms.len()).filter(|&a| joined[a]) {
            for b in (0..rooms.len()).filter(|&b| !joined[b]) {
                if best.is_none_or(|(d, _, _)| dist(a, b) < d) {
                    best = Some((dist(a, b), a, b));
                }
            }
        }
        let (_, a, b) = best.expect("an unjoined room remains");
        joined[b] = true;
        edges.push((a, b));
    }
    let mut others: Vec<(f64, usize, usize)> = (0..rooms.len())
        .flat_map(|a| ((a + 1)..rooms.len()).map(move |b| (a, b)))
        .filter(|&(a, b)| !edges.contains(&(a, b)) && !edges.contains(&(b, a)))
        .map(|(a, b)| (dist(a, b), a, b))
        .collect();
    others.sort_by(|x, y| x.0.total_cmp(&y.0).then((x.1, x.2).cmp(&(y.1, y.2))));
    edges.extend(others.iter().take(cfg.loops).map(|&(_, a, b)| (a, b)));

    // Each corridor as its polyline (from a room centre) and width; doors come later,
    // once every corridor is carved, so that no corridor carves a doorway away.
    let mut corridors: Vec<(Vec<(f64, f64)>, f64, Option<usize>, Option<usize>)> = Vec::new();
    for &(a, b) in &edges {
        let (pa, pb) = (rooms[a].c, rooms[b].c);
        let width = u(cfg.min_corridor_width_m, cfg.max_corridor_width_m);
        let line = match u(0.0, 1.0) {
            x if x < 0.4 => vec![pa, pb],
            x if x < 0.7 => vec![pa, (pb.0, pa.1), pb],
            _ => vec![pa, (pa.0, pb.1), pb],
        };
        corridors.push((line, width, Some(a), Some(b)));
    }
    // 3. Dead ends: out of a room, shortened until they fit on the arena.
    for _ in 0..cfg.dead_ends {
        let a = (u(0.0, rooms.len() as f64) as usize).min(rooms.len() - 1);
        let width = u(cfg.min_corridor_width_m, cfg.max_corridor_width_m.min(0.8));
        let dir = u(-PI, PI);
        let mut len = rooms[a].radius() + u(1.0, 2.5);
        let p = rooms[a].c;
        let end = loop {
            let e = (p.0 + len * dir.cos(), p.1 + len * dir.sin());
            if e.0.abs().max(e.1.abs()) + width / 2.0 <= usable || len < 0.1 {
                break e;
            }
            len -= 0.1;
        };
        corridors.push((vec![p, end], width, Some(a), None));
    }
    for (line, width, _, _) in &corridors {
        for s in line.windows(2) {
            carve.capsule(s[0], s[1], *width, true);
        }
    }

    // 4. Doorways where a corridor leaves a room: a slab across it with an opening.
    let mut doors = 0;
    for (line, width, from, to) in &corridors {
        let ends = [
            (from, line[0], line[1]),
            (to, line[line.len() - 1], line[line.len() - 2]),
        ];
        for (room, centre, toward) in ends {
            let Some(&room) = room.as_ref() else { continue };
            let door = 2.0 * cfg.clearance_m + u(cfg.door_margin_min_m, cfg.door_margin_max_m);
            if u(0.0, 1.0) >= cfg.door_probability || *width < door + 0.1 {
                continue;
            }
            let (dx, dy) = (toward.0 - centre.0, toward.1 - centre.1);
            let len = dx.hypot(dy);
            if len <= 0.0 {
                continue;
            }
            let d = (dx / len, dy / len);
            // Where the corridor's axis leaves the room, then 1.5 cells beyond.
            let mut t = 0.0;
            while t < len && rooms[room].contains((centre.0 + t * d.0, centre.1 + t * d.1), 0.0) {
                t += res / 2.0;
            }
            if t >= len {
                continue;
            }
            let s = (
                centre.0 + (t + 1.5 * res) * d.0,
                centre.1 + (t + 1.5 * res) * d.1,
            );
            let thick = if u(0.0, 1.0) < 0.5 { 1.0 } else { 2.0 } * res / 2.0;
            let reach = width / 2.0 + 2.0 * res;
            let slab = |p: (f64, f64)| {
                let (px, py) = (p.0 - s.0, p.1 - s.1);
                let (along, across) = (px * d.0 + py * d.1, (-px * d.1 + py * d.0).abs());
                along.abs() <= thick && across > door / 2.0 && across <= reach
            };
            // Only where the corridor is alone: a slab that would cut into another room
            // or corridor would stand as a stub in open space, not as a doorway.
            let (lo, hi) = ((s.0 - reach, s.1 - reach), (s.0 + reach, s.1 + reach));
            let (a, b) = (g.cell_of(lo.0, lo.1), g.cell_of(hi.0, hi.1));
            let alone = (a.y..=b.y).all(|y| {
                (a.x..=b.x).all(|x| {
                    let c = Cell::new(x, y);
                    let p = g.center_of(c);
                    let free = g.index(c).is_some_and(|i| carve.cells[i]);
                    !(free && slab(p))
                        || point_segment_distance(p, centre, toward) <= width / 2.0 + res
                })
            });
            if alone {
                carve.paint(lo, hi, false, slab);
                doors += 1;
            }
        }
    }

    // 5. Boxes inside rooms, clear of the sides, of each other and of the start.
    let mut boxes: Vec<Rect> = Vec::new();
    for (ri, room) in rooms.iter().enumerate() {
        let n = u(0.0, cfg.max_boxes_per_room as f64 + 1.0) as usize;
        for _ in 0..n.min(cfg.max_boxes_per_room) {
            let half = (u(0.075, 0.2), u(0.075, 0.2));
            let r = half.0.hypot(half.1);
            let room_free = (
                room.half.0 - r - cfg.box_gap_m,
                room.half.1 - r - cfg.box_gap_m,
            );
            if room_free.0 <= 0.0 || room_free.1 <= 0.0 {
                continue;
            }
            let (lu, lv) = (u(-room_free.0, room_free.0), u(-room_free.1, room_free.1));
            let (s, c) = room.angle.sin_cos();
            let centre = (room.c.0 + c * lu - s * lv, room.c.1 + s * lu + c * lv);
            let b = Rect {
                c: centre,
                half,
                angle: u(0.0, PI),
            };
            let near_start =
                ri == 0 && (centre.0 - room.c.0).hypot(centre.1 - room.c.1) < r + cfg.box_gap_m;
            let near_box = boxes.iter().any(|o| {
                (o.c.0 - centre.0).hypot(o.c.1 - centre.1) < o.radius() + r + cfg.box_gap_m
            });
            if !(near_start || near_box) {
                boxes.push(b);
            }
        }
    }
    for b in &boxes {
        carve.rect(b, false);
    }

    // 6. Walls 1-3 cells thick, the thickness drawn per square metre.
    let block = (1.0 / res).round().max(1.0) as i32;
    let blocks_x = g.width as i32 / block + 1;
    let thickness: Vec<i32> = (0..blocks_x * (g.height as i32 / block + 1))
        .map(|_| 1 + (u(0.0, 3.0) as i32).min(2))
        .collect();
    let mut grid = OccupancyGrid::new(g);
    let (w, h) = (g.width as i32, g.height as i32);
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let t = thickness[((y / block) * blocks_x + x / block) as usize].min(MAX_WALL_CELLS);
            let wall = !carve.cells[i]
                && (-t..=t).any(|dy| {
                    (-t..=t).any(|dx| {
                        let (cx, cy) = (x + dx, y + dy);
                        (0..w).contains(&cx)
                            && (0..h).contains(&cy)
                            && carve.cells[(cy * w + cx) as usize]
                    })
                });
            grid.cells[i] = if wall { LOG_ODDS_MAX } else { LOG_ODDS_MIN };
        }
    }
    let theta = u(-PI, PI);
    Ok(Arena {
        grid,
        start: Pose2::new(rooms[0].c.0, rooms[0].c.1, theta),
        rooms: rooms.iter().map(|r| r.c).collect(),
        corridors: corridors.len(),
        doors,
        boxes: boxes.len(),
        posts: 0,
        partitions: 0,
        turn_rad: 0.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::coverage::reachable_area;
    use crate::planning::astar::{AstarConfig, AstarPlanner};
    use crate::planning::obstacle_distance::ObstacleDistanceGrid;

    fn arena(seed: u64) -> Arena {
        generate(&ArenaConfig {
            seed,
            ..Default::default()
        })
        .unwrap()
    }

    #[test]
    fn one_seed_one_arena() {
        let (a, b, c) = (arena(3), arena(3), arena(4));
        assert_eq!(a.grid.cells, b.grid.cells);
        assert_eq!(a.start, b.start);
        assert_ne!(a.grid.cells, c.grid.cells);
    }

    #[test]
    fn arenas_are_closed_varied_and_the_planner_reaches_every_room() {
        let (mut doors, mut boxes, mut loops) = (0, 0, 0);
        for seed in 1..=12 {
            let a = arena(seed);
            let g = a.grid.geometry;
            // Closed: nothing reachable by the robot's disc touches the grid's border.
            let reach = reachable_area(&a.grid, &a.start, 0.1);
            let area = reach.iter().filter(|r| **r).count() as f64 * 0.0025;
            assert!(area > 4.0, "seed {seed}: only {area} m2 reachable");
            for (i, _) in reach.iter().enumerate().filter(|(_, r)| **r) {
                let c = g.cell_at(i);
                assert!(c.x > BORDER && c.y > BORDER, "seed {seed}: open at {c:?}");
                assert!(c.x < g.width as i32 - 1 - BORDER && c.y < g.height as i32 - 1 - BORDER);
            }
            // The planner's clearance passes every doorway: what the disc of 0.1 m reaches,
            // the planner at 0.15 m reaches nearly all of (less the strips along walls).
            let d = ObstacleDistanceGrid::new(&a.grid);
            let mut planner = AstarPlanner::new();
            let astar = AstarConfig {
                robot_radius_m: 0.15,
                wall_cost: None,
                escape_radius_m: None,
            };
            assert!(
                planner.explore_from(&d, (a.start.x, a.start.y), &astar),
                "seed {seed}"
            );
            // Every room is reached through its doorways (a cell within 0.4 m of its
            // centre: a box may stand on the centre itself).
            for &(x, y) in &a.rooms {
                let reached = (0..g.len()).any(|i| {
                    let p = g.center_of(g.cell_at(i));
                    (p.0 - x).hypot(p.1 - y) < 0.4 && planner.reached_cost(i).is_some()
                });
                assert!(reached, "seed {seed}: room at ({x:.2}, {y:.2}) not reached");
            }
            doors += a.doors;
            boxes += a.boxes;
            loops += usize::from(a.corridors > a.rooms.len() - 1);
        }
        assert!(
            doors > 12 && boxes > 6 && loops > 6,
            "{doors} doors, {boxes} boxes, {loops}"
        );
    }

    #[test]
    fn bad_values_are_named() {
        let e = generate(&ArenaConfig {
            max_corridor_width_m: 0.2,
            ..Default::default()
        })
        .unwrap_err();
        assert!(e.contains("max_corridor_width_m"), "{e}");
        let e = generate(&ArenaConfig {
            size_m: 0.5,
            ..Default::default()
        })
        .unwrap_err();
        assert!(e.contains("size_m"), "{e}");
    }
}

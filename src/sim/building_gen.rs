//! Seeded buildings: the `Building` kind of `arena_gen` (`world: Generated((kind:
//! Building, seed: 7, size_m: 12.0))`), the worlds a robot meets indoors.
//!
//! Everything is laid out in the building's own frame (axis aligned, centred on the
//! origin), then turned into the world's:
//! 1. The building: a rectangle whose longer side is `size_m` and shorter side
//!    `size_m / U(1, max_aspect)`, turned by `U(-max_turn_deg, max_turn_deg)` about the
//!    world origin. Outer walls 1-3 cells thick, drawn per side, with no opening.
//! 2. Rooms by binary space partition: a region longer than `max_room_m` is split, a
//!    shorter one that holds two rooms of `min_room_m` is split with
//!    `split_probability`; the split crosses the longer side at a uniform position. Each
//!    partition is a wall 1-2 cells thick running from wall to wall.
//! 3. Doors: every partition gets one door, and a second with `two_door_probability`, of
//!    free width `U(min_door_m, max_door_m)`, `door_end_gap_m` from the partition's ends
//!    and from the partitions that meet it. A partition splits a region in two, so one
//!    door in each joins every room.
//! 4. Furniture in each room, `item_gap_m` from the room's walls and from each other and
//!    `door_clear_m` from every door's opening and from the start, so no item closes a
//!    passage: up to `max_free_partitions_per_room` free-standing partitions (one cell
//!    thick, of length `U(min_free_partition_m, max_free_partition_m)`, at any angle)
//!    and up to `max_posts_per_room` round posts of diameter `U(min_post_m,
//!    max_post_m)` (table and chair legs, bins).
//! 5. Rasterising: a cell is a wall when its centre lies inside a wall shape. A wall at
//!    an angle is drawn at least `res (|cos| + |sin|)` thick, so its cells are joined
//!    side to side and no lidar beam slips between two diagonal neighbours; a door is cut
//!    wider by the cell's extent along the wall, so its free width holds between the
//!    cells' edges; a post thinner than a cell still fills the cell its centre is in.
//!
//! The start is the centre of a random room at a random heading. One seed gives one
//! building, on any machine: every draw comes from one xoshiro stream seeded with
//! SplitMix64. See also: binary space partitioning,
//! <https://en.wikipedia.org/wiki/Binary_space_partitioning>.

use std::f64::consts::PI;

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

use super::arena_shapes::{Aabb, BORDER, Draw, FACE_EPS_M, Mask, subtract, turned};
use super::building_config::BuildingConfig;
use super::building_config::door_slack_m;
use super::building_furnish::{FreePartition, Post, furnish};
use crate::core::rng::splitmix64;
use crate::geometry::Pose2;
use crate::mapping::log_odds::{LOG_ODDS_MAX, LOG_ODDS_MIN};
use crate::mapping::{GridGeometry, OccupancyGrid};

/// Outer walls are 1 to this many cells thick.
const MAX_OUTER_CELLS: i32 = 3;

/// A door: where it is and how wide.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Door {
    /// The opening's centre, world m.
    pub centre: (f64, f64),
    /// Unit vector along the wall, world frame.
    pub along: (f64, f64),
    /// Free width as drawn, m (on the grid it is up to a few centimetres wider, within
    /// `[min_door_m, max_door_m]`).
    pub width_m: f64,
    /// Half the thickness of the partition it is cut in, as drawn, m.
    pub wall_half_m: f64,
}

/// A building as laid out, world frame: what the grid is painted from.
#[derive(Clone, Debug)]
pub struct BuildingPlan {
    /// The building's sides along its own axes (free inside the outer walls), m.
    pub sides_m: (f64, f64),
    /// Its turn from the world's axes, rad.
    pub turn_rad: f64,
    /// The doors of the partitions.
    pub doors: Vec<Door>,
    /// Posts: centre (world m) and diameter (m).
    pub posts: Vec<((f64, f64), f64)>,
    /// Free-standing partitions, as segments (world m).
    pub free_partitions: Vec<((f64, f64), (f64, f64))>,
    /// Partitions between rooms.
    pub partitions: usize,
}

/// A region of the partition: its free inside, and the far faces of the walls around
/// it (where a partition splitting it ends, so that it joins them cell to cell).
#[derive(Clone, Copy, Debug)]
struct Region {
    inside: Aabb,
    far: Aabb,
}

/// A partition between two regions, building frame. `vertical`: along the y axis at
/// x = `at`; else along x at y = `at`.
#[derive(Clone, Copy, Debug)]
struct Partition {
    vertical: bool,
    at: f64,
    half_m: f64,
    half_drawn_m: f64,
    /// The free stretch it crosses, along its axis.
    span: (f64, f64),
    /// Where it ends, along its axis (the far faces of the walls it joins).
    ends: (f64, f64),
}

impl Partition {
    /// A point at `t` along it, at `off` across it, building frame.
    fn point(&self, t: f64, off: f64) -> (f64, f64) {
        if self.vertical {
            (self.at + off, t)
        } else {
            (t, self.at + off)
        }
    }
}

/// The building's outline, building frame: its sides, turn and outer walls.
struct Shell {
    inside: Aabb,
    outer: Aabb,
    turn: f64,
    /// How far a cell reaches from its centre across a wall at the turn, m:
    /// `res (|cos| + |sin|) / 2`.
    extent: f64,
    res: f64,
    walls: Vec<Aabb>,
}

impl Shell {
    /// Half the drawn thickness of a wall of `cells` cells at the turn: at least
    /// `extent`, so that its cells join side to side.
    fn drawn_half(&self, cells: i32) -> f64 {
        (f64::from(cells) * self.res / 2.0).max(self.extent) + FACE_EPS_M
    }
}

/// A generated building.
#[derive(Clone, Debug)]
pub struct Building {
    /// The world: walls at [`LOG_ODDS_MAX`], everything else free.
    pub grid: OccupancyGrid,
    /// Where the robot starts: a random room's centre, at a random heading.
    pub start: Pose2,
    /// The rooms' centres, the start's first.
    pub rooms: Vec<(f64, f64)>,
    /// What the grid was painted from.
    pub plan: BuildingPlan,
}

/// Generates the building of `seed` with a longer side of `size_m` on cells of
/// `meters_per_cell` (see the file header).
///
/// # Errors
/// The message of [`BuildingConfig::validate`], or a door that finds no room (which the
/// validation rules out).
pub fn generate_building(
    seed: u64,
    size_m: f64,
    meters_per_cell: f64,
    b: &BuildingConfig,
) -> Result<Building, String> {
    b.validate(size_m, meters_per_cell)?;
    let mut draw = Draw(Xoshiro256PlusPlus::seed_from_u64(splitmix64(
        seed ^ 0xB_111D,
    )));
    let mut shell = outline(size_m, meters_per_cell, b, &mut draw);
    let (mut rooms, parts) = split_rooms(&shell, b, &mut draw);
    let mut doors = Vec::new();
    for p in &parts {
        let pieces = cut_doors(p, &parts, &shell, b, &mut draw, &mut doors)
            .map_err(|e| format!("seed {seed}: {e}"))?;
        shell.walls.extend(pieces);
    }
    let first = draw.index(rooms.len());
    rooms.swap(0, first);
    let start = rooms[0].centre();
    let heading = draw.u(-PI, PI);
    let openings: Vec<_> = doors.iter().map(Door::opening).collect();
    let (turn, res) = (shell.turn, shell.res);
    let (posts, free_parts) = furnish(&rooms, start, &openings, (turn, res), b, &mut draw);

    let world = |p: (f64, f64)| turned(p, turn);
    let plan = BuildingPlan {
        sides_m: (
            shell.inside.hi.0 - shell.inside.lo.0,
            shell.inside.hi.1 - shell.inside.lo.1,
        ),
        turn_rad: turn,
        doors: doors
            .iter()
            .map(|d| Door {
                centre: world(d.centre),
                along: world(d.along),
                ..*d
            })
            .collect(),
        posts: posts.iter().map(|&(c, d)| (world(c), d)).collect(),
        free_partitions: free_parts
            .iter()
            .map(|&(a, z, _)| (world(a), world(z)))
            .collect(),
        partitions: parts.len(),
    };
    let s = world(start);
    Ok(Building {
        grid: rasterise(&shell, &posts, &free_parts),
        start: Pose2::new(s.0, s.1, heading),
        rooms: rooms.iter().map(|r| world(r.centre())).collect(),
        plan,
    })
}

impl Door {
    /// The opening, from one end to the other.
    fn opening(&self) -> ((f64, f64), (f64, f64)) {
        let h = self.width_m / 2.0;
        let (c, a) = (self.centre, self.along);
        (
            (c.0 - h * a.0, c.1 - h * a.1),
            (c.0 + h * a.0, c.1 + h * a.1),
        )
    }
}

/// Step 1: the building's sides, turn and outer walls.
fn outline(size_m: f64, res: f64, b: &BuildingConfig, draw: &mut Draw) -> Shell {
    let short = size_m / draw.u(1.0, b.max_aspect);
    let (sx, sy) = if draw.chance(0.5) {
        (size_m, short)
    } else {
        (short, size_m)
    };
    let turn = draw.u(-b.max_turn_deg, b.max_turn_deg).to_radians();
    let (sin, cos) = turn.sin_cos();
    let inside = Aabb {
        lo: (-sx / 2.0, -sy / 2.0),
        hi: (sx / 2.0, sy / 2.0),
    };
    let mut shell = Shell {
        inside,
        outer: inside,
        turn,
        extent: res / 2.0 * (cos.abs() + sin.abs()),
        res,
        walls: Vec::new(),
    };
    // Thickness per side: left, bottom, right, top.
    let t: Vec<f64> = (0..4)
        .map(|_| 2.0 * shell.drawn_half(1 + (draw.u(0.0, 3.0) as i32).min(MAX_OUTER_CELLS - 1)))
        .collect();
    let outer = Aabb {
        lo: (inside.lo.0 - t[0], inside.lo.1 - t[1]),
        hi: (inside.hi.0 + t[2], inside.hi.1 + t[3]),
    };
    shell.outer = outer;
    shell.walls = vec![
        Aabb::spanning(outer.lo, (inside.lo.0, outer.hi.1)),
        Aabb::spanning(outer.lo, (outer.hi.0, inside.lo.1)),
        Aabb::spanning((inside.hi.0, outer.lo.1), outer.hi),
        Aabb::spanning((outer.lo.0, inside.hi.1), outer.hi),
    ];
    shell
}

/// Step 2: rooms by binary space partition, depth first, the lower half first.
fn split_rooms(shell: &Shell, b: &BuildingConfig, draw: &mut Draw) -> (Vec<Aabb>, Vec<Partition>) {
    let mut todo = vec![Region {
        inside: shell.inside,
        far: shell.outer,
    }];
    let (mut rooms, mut parts) = (Vec::new(), Vec::new());
    while let Some(r) = todo.pop() {
        let (w, h) = (r.inside.hi.0 - r.inside.lo.0, r.inside.hi.1 - r.inside.lo.1);
        let vertical = w >= h;
        let cells = 1 + i32::from(draw.chance(0.5));
        let half = f64::from(cells) * shell.res / 2.0;
        let long = w.max(h);
        let splits = long >= 2.0 * b.min_room_m + 2.0 * half
            && (long > b.max_room_m || draw.chance(b.split_probability));
        if !splits {
            rooms.push(r.inside);
            continue;
        }
        let axis = |p: (f64, f64)| if vertical { p.0 } else { p.1 };
        let other = |p: (f64, f64)| if vertical { p.1 } else { p.0 };
        let (lo, hi) = (axis(r.inside.lo), axis(r.inside.hi));
        let at = draw.u(lo + b.min_room_m + half, hi - b.min_room_m - half);
        let p = Partition {
            vertical,
            at,
            half_m: half,
            half_drawn_m: shell.drawn_half(cells),
            span: (other(r.inside.lo), other(r.inside.hi)),
            ends: (other(r.far.lo), other(r.far.hi)),
        };
        parts.push(p);
        let (mut low, mut high) = (r, r);
        if vertical {
            (low.inside.hi.0, low.far.hi.0) = (at - half, at + p.half_drawn_m);
            (high.inside.lo.0, high.far.lo.0) = (at + half, at - p.half_drawn_m);
        } else {
            (low.inside.hi.1, low.far.hi.1) = (at - half, at + p.half_drawn_m);
            (high.inside.lo.1, high.far.lo.1) = (at + half, at - p.half_drawn_m);
        }
        todo.push(high);
        todo.push(low);
    }
    (rooms, parts)
}

/// Step 3: the doors of partition `p` (pushed onto `doors`, building frame), each clear
/// of its ends and of the partitions meeting it; returns its wall pieces between them.
fn cut_doors(
    p: &Partition,
    parts: &[Partition],
    shell: &Shell,
    b: &BuildingConfig,
    draw: &mut Draw,
    doors: &mut Vec<Door>,
) -> Result<Vec<Aabb>, String> {
    let (gap, extent) = (b.door_end_gap_m, shell.extent);
    let meets: Vec<(f64, f64)> = parts
        .iter()
        .filter(|q| q.vertical != p.vertical && q.at > p.span.0 && q.at < p.span.1)
        .filter(|q| {
            (q.span.0 - (p.at + p.half_m)).abs() < 1e-9
                || (q.span.1 - (p.at - p.half_m)).abs() < 1e-9
        })
        .map(|q| (q.at - q.half_drawn_m - gap, q.at + q.half_drawn_m + gap))
        .collect();
    let mut free = subtract(p.span.0 + gap, p.span.1 - gap, &meets);
    let mut cuts: Vec<(f64, f64)> = Vec::new();
    // A door comes out on the grid up to the slack wider than drawn (see `door_slack_m`).
    let widest = (b.max_door_m - door_slack_m(shell.res, shell.turn)).max(b.min_door_m);
    let n = 1 + usize::from(draw.chance(b.two_door_probability));
    for k in 0..n {
        let longest = free.iter().map(|(x, y)| y - x).fold(0.0, f64::max);
        let width = draw.u(b.min_door_m, widest).min(longest - 2.0 * extent);
        if width < b.min_door_m {
            if k == 0 {
                return Err(format!(
                    "no room for a door in a partition of {:.2} m",
                    p.span.1 - p.span.0
                ));
            }
            break;
        }
        // Cut wider by the cells' reach so that the free width holds between their edges.
        let cut = width / 2.0 + extent;
        let fits: Vec<(f64, f64)> = free
            .iter()
            .copied()
            .filter(|(x, y)| y - x >= 2.0 * cut)
            .collect();
        let (x, y) = fits[draw.index(fits.len())];
        let c = draw.u(x + cut, y - cut);
        cuts.push((c - cut, c + cut));
        free = free
            .iter()
            .flat_map(|&(x, y)| subtract(x, y, &[(c - cut - gap, c + cut + gap)]))
            .collect();
        doors.push(Door {
            centre: p.point(c, 0.0),
            along: if p.vertical { (0.0, 1.0) } else { (1.0, 0.0) },
            width_m: width,
            wall_half_m: p.half_drawn_m,
        });
    }
    cuts.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(subtract(p.ends.0, p.ends.1, &cuts)
        .into_iter()
        .map(|(s, e)| Aabb::spanning(p.point(s, -p.half_drawn_m), p.point(e, p.half_drawn_m)))
        .collect())
}

/// Step 5: the grid, square and centred on the building, large enough for it turned.
fn rasterise(shell: &Shell, posts: &[Post], free_parts: &[FreePartition]) -> OccupancyGrid {
    let (res, turn) = (shell.res, shell.turn);
    let (sin, cos) = turn.sin_cos();
    let half = (
        shell.outer.hi.0.max(-shell.outer.lo.0),
        shell.outer.hi.1.max(-shell.outer.lo.1),
    );
    let reach =
        (half.0 * cos.abs() + half.1 * sin.abs()).max(half.0 * sin.abs() + half.1 * cos.abs());
    let g = GridGeometry::centered(2.0 * reach + f64::from(2 * (BORDER + 2)) * res, res);
    let mut mask = Mask::new(g, false);
    for w in &shell.walls {
        mask.rect(&w.turned(turn), true);
    }
    for &(a, z, r) in free_parts {
        mask.capsule(turned(a, turn), turned(z, turn), 2.0 * r, true);
    }
    for &(c, d) in posts {
        let c = turned(c, turn);
        mask.capsule(c, c, d, true);
        // A post thinner than a cell still fills the cell its centre is in.
        if let Some(i) = g.index(g.cell_of(c.0, c.1)) {
            mask.cells[i] = true;
        }
    }
    let mut grid = OccupancyGrid::new(g);
    for (cell, &wall) in grid.cells.iter_mut().zip(&mask.cells) {
        *cell = if wall { LOG_ODDS_MAX } else { LOG_ODDS_MIN };
    }
    grid
}

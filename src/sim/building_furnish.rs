//! Step 4 of `building_gen`: the furniture of a building's rooms, free-standing
//! partitions and round posts, placed where they close no passage.

use std::f64::consts::PI;

use super::arena_shapes::{Aabb, Draw, FACE_EPS_M, segment_distance};
use super::building_config::BuildingConfig;

/// Tries to place each item before giving it up.
const ITEM_TRIES: usize = 12;

/// A door's opening, from one end to the other, building frame.
pub(super) type Opening = ((f64, f64), (f64, f64));
/// A post (centre, diameter) in the building frame.
pub(super) type Post = ((f64, f64), f64);
/// A free-standing partition: its segment and drawn half thickness, building frame.
pub(super) type FreePartition = ((f64, f64), (f64, f64), f64);

/// Step 4: the items of each room, free-standing partitions then posts, each kept
/// `item_gap_m` from the room's walls and the other items and `door_clear_m` from the
/// doors' openings and the start; `(turn, res)`: the building's turn (rad) and the cell
/// side (m), which set how thick a partition is drawn. Each is a capsule (a post's segment is a point).
pub(super) fn furnish(
    rooms: &[Aabb],
    start: (f64, f64),
    doors: &[Opening],
    (turn, res): (f64, f64),
    b: &BuildingConfig,
    draw: &mut Draw,
) -> (Vec<Post>, Vec<FreePartition>) {
    let openings: Vec<Opening> = doors
        .iter()
        .copied()
        .chain(std::iter::once((start, start)))
        .collect();
    let mut items: Vec<FreePartition> = Vec::new();
    let (mut posts, mut free_parts) = (Vec::new(), Vec::new());
    for room in rooms {
        let wanted_parts = draw.upto(b.max_free_partitions_per_room);
        let wanted_posts = draw.upto(b.max_posts_per_room);
        for k in 0..wanted_parts + wanted_posts {
            let is_post = k >= wanted_parts;
            for _ in 0..ITEM_TRIES {
                let c = (draw.u(room.lo.0, room.hi.0), draw.u(room.lo.1, room.hi.1));
                let (half_len, angle, r) = if is_post {
                    (0.0, 0.0, draw.u(b.min_post_m, b.max_post_m) / 2.0)
                } else {
                    let angle = draw.u(0.0, PI);
                    let (s, co) = (angle + turn).sin_cos();
                    let r = res / 2.0 * (s.abs() + co.abs()) + FACE_EPS_M;
                    let len = draw.u(b.min_free_partition_m, b.max_free_partition_m);
                    (len / 2.0, angle, r)
                };
                let (s, co) = angle.sin_cos();
                let seg = (
                    (c.0 - half_len * co, c.1 - half_len * s),
                    (c.0 + half_len * co, c.1 + half_len * s),
                );
                let m = b.item_gap_m + r;
                let in_room = [seg.0, seg.1].iter().all(|e| {
                    e.0 >= room.lo.0 + m
                        && e.0 <= room.hi.0 - m
                        && e.1 >= room.lo.1 + m
                        && e.1 <= room.hi.1 - m
                });
                let clear = in_room
                    && openings
                        .iter()
                        .all(|&o| segment_distance(seg, o) - r >= b.door_clear_m)
                    && items
                        .iter()
                        .all(|&(a, z, q)| segment_distance(seg, (a, z)) - r - q >= b.item_gap_m);
                if clear {
                    items.push((seg.0, seg.1, r));
                    if is_post {
                        posts.push((c, 2.0 * r));
                    } else {
                        free_parts.push((seg.0, seg.1, r));
                    }
                    break;
                }
            }
        }
    }
    (posts, free_parts)
}

//! Short pose tracks (odometry, known poses) kept in time order, and the pose of such a
//! track at a given time.

use crate::geometry::{Pose2, StampedPose, interpolate_track};

/// How long odometry and known poses are kept, seconds.
pub const HISTORY_S: f64 = 60.0;

/// Appends `new` to `track`, dropping samples that do not move time forward, and
/// forgets what is older than [`HISTORY_S`] before the newest sample (keeping one).
pub fn append_history(track: &mut Vec<StampedPose>, new: impl IntoIterator<Item = StampedPose>) {
    for p in new {
        // Keep the track sorted; drop samples that do not move time forward.
        if track.last().is_none_or(|l| p.t > l.t) {
            track.push(p);
        }
    }
    if let Some(last) = track.last().map(|l| l.t) {
        let keep_from = track.partition_point(|p| p.t < last - HISTORY_S);
        if keep_from > 0 {
            track.drain(..keep_from.min(track.len() - 1));
        }
    }
}

/// The pose of a track at `t`, linearly interpolated, clamped to its ends.
pub fn pose_at(track: &[StampedPose], t: f64) -> Option<Pose2> {
    let (first, last) = (track.first()?, track.last()?);
    if t <= first.t {
        return Some(first.pose);
    }
    if t >= last.t {
        return Some(last.pose);
    }
    interpolate_track(track, t)
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::fixtures::pose_on_x as at;

    #[test]
    fn history_stays_sorted_and_forgets_old_samples() {
        let mut track = Vec::new();
        append_history(
            &mut track,
            [at(0.0, 0.0), at(1.0, 1.0), at(0.5, 9.0), at(1.0, 9.0)],
        );
        assert_eq!(track, vec![at(0.0, 0.0), at(1.0, 1.0)]);
        append_history(&mut track, [at(HISTORY_S + 0.5, 2.0)]);
        assert_eq!(track, vec![at(1.0, 1.0), at(HISTORY_S + 0.5, 2.0)]);
        append_history(&mut track, [at(3.0 * HISTORY_S, 3.0)]);
        assert_eq!(
            track,
            vec![at(3.0 * HISTORY_S, 3.0)],
            "the newest is always kept"
        );
    }

    #[test]
    fn pose_at_interpolates_and_clamps() {
        let track = [at(1.0, 1.0), at(2.0, 3.0)];
        assert_eq!(pose_at(&track, 1.5).unwrap().x, 2.0);
        assert_eq!(pose_at(&track, 0.0).unwrap().x, 1.0);
        assert_eq!(pose_at(&track, 5.0).unwrap().x, 3.0);
        assert!(pose_at(&[], 1.0).is_none());
    }
}

//! Planar geometry shared by every stage: the one pose type, the one angle wrap,
//! and pose interpolation in time.
//!
//! Conventions: metres and radians, x forward, y left, heading counter-clockwise
//! from the world x axis (REP 103). Every angle the stack keeps is wrapped by
//! [`wrap_angle`] into (-pi, pi].

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

/// Wraps an angle into (-pi, pi].
///
/// # Example
/// ```
/// use botlab::geometry::wrap_angle;
/// assert!((wrap_angle(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
/// ```
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    let mut r = a % (2.0 * PI);
    if r <= -PI {
        r += 2.0 * PI;
    } else if r > PI {
        r -= 2.0 * PI;
    }
    r
}

/// Distance from point `p` to the segment `a`-`b`: to `a + t (b - a)` with `t` the
/// projection of `p`, clamped to [0, 1].
pub fn point_segment_distance(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a.0 + t * dx - p.0).hypot(a.1 + t * dy - p.1)
}

/// A robot pose in the plane: position in metres and heading in radians.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pose2 {
    /// x in metres.
    pub x: f64,
    /// y in metres.
    pub y: f64,
    /// Heading in radians, counter-clockwise from the world x axis.
    pub theta: f64,
}

impl Pose2 {
    /// A pose from its three coordinates (the heading is wrapped).
    pub const fn new(x: f64, y: f64, theta: f64) -> Self {
        Self { x, y, theta }
    }

    /// Euclidean distance between the positions of two poses, in metres.
    #[inline]
    pub fn distance(&self, other: &Pose2) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }

    /// Composition `self ⊕ delta`: `delta` is expressed in the frame of `self`.
    pub fn compose(&self, delta: &Pose2) -> Pose2 {
        let (s, c) = self.theta.sin_cos();
        Pose2::new(
            self.x + c * delta.x - s * delta.y,
            self.y + s * delta.x + c * delta.y,
            wrap_angle(self.theta + delta.theta),
        )
    }

    /// The pose of `other` in the frame of `self` (`self⁻¹ ⊕ other`).
    pub fn relative(&self, other: &Pose2) -> Pose2 {
        let (s, c) = self.theta.sin_cos();
        let dx = other.x - self.x;
        let dy = other.y - self.y;
        Pose2::new(
            c * dx + s * dy,
            -s * dx + c * dy,
            wrap_angle(other.theta - self.theta),
        )
    }

    /// Linear interpolation of position and shortest-arc interpolation of heading;
    /// `t` = 0 gives `self`, 1 gives `other`.
    pub fn lerp(&self, other: &Pose2, t: f64) -> Pose2 {
        Pose2::new(
            self.x + (other.x - self.x) * t,
            self.y + (other.y - self.y) * t,
            wrap_angle(self.theta + wrap_angle(other.theta - self.theta) * t),
        )
    }
}

/// A pose with the time it holds at, in seconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StampedPose {
    /// Time in seconds.
    pub t: f64,
    /// The pose at `t`.
    pub pose: Pose2,
}

/// Interpolates a time-sorted pose track at time `t`; `None` when `t` lies outside it.
///
/// Binary search, then [`Pose2::lerp`] between the two neighbours.
pub fn interpolate_track(track: &[StampedPose], t: f64) -> Option<Pose2> {
    let first = track.first()?;
    let last = track.last()?;
    if t < first.t || t > last.t {
        return None;
    }
    let i = track.partition_point(|p| p.t <= t);
    if i == 0 {
        return Some(first.pose);
    }
    if i >= track.len() {
        return Some(last.pose);
    }
    let (a, b) = (&track[i - 1], &track[i]);
    let span = b.t - a.t;
    let u = if span > 0.0 { (t - a.t) / span } else { 0.0 };
    Some(a.pose.lerp(&b.pose, u))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_range() {
        for k in -20..=20 {
            let a = k as f64 * 0.7;
            let w = wrap_angle(a);
            assert!(w > -PI && w <= PI, "{a} -> {w}");
            assert!(
                ((a - w) / (2.0 * PI)).fract().abs() < 1e-9
                    || ((a - w) / (2.0 * PI)).fract().abs() > 1.0 - 1e-9
            );
        }
        assert_eq!(wrap_angle(-PI), PI);
    }

    #[test]
    fn compose_and_relative_are_inverse() {
        let a = Pose2::new(1.0, -2.0, 0.7);
        let b = Pose2::new(-0.3, 0.5, -2.9);
        let d = a.relative(&b);
        let b2 = a.compose(&d);
        assert!(b.distance(&b2) < 1e-12);
        assert!(wrap_angle(b.theta - b2.theta).abs() < 1e-12);
    }

    #[test]
    fn lerp_takes_short_arc() {
        let a = Pose2::new(0.0, 0.0, 3.0);
        let b = Pose2::new(2.0, 0.0, -3.0);
        let m = a.lerp(&b, 0.5);
        assert!((m.x - 1.0).abs() < 1e-12);
        assert!((m.theta.abs() - PI).abs() < 1e-9);
    }

    #[test]
    fn interpolate_track_inside_and_outside() {
        let track = [
            StampedPose {
                t: 0.0,
                pose: Pose2::new(0.0, 0.0, 0.0),
            },
            StampedPose {
                t: 1.0,
                pose: Pose2::new(1.0, 0.0, 0.0),
            },
        ];
        assert!((interpolate_track(&track, 0.25).unwrap().x - 0.25).abs() < 1e-12);
        assert!(interpolate_track(&track, -0.1).is_none());
        assert!(interpolate_track(&track, 1.1).is_none());
    }
}

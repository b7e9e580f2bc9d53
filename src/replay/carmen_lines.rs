//! The field-by-field parsing of CARMEN log lines (`FLASER`, `RAWLASERk`,
//! `ROBOTLASERk`, `ODOM`); the formats are listed in `carmen`'s header (CARMEN logger,
//! `../shared/data/README.md`, "carmen/"). Errors say which field failed; `carmen` adds
//! the file and line.

use crate::geometry::Pose2;
use crate::replay::carmen::{CarmenLaser, CarmenOdom, FLASER_MAX_RANGE_M, LaserSource};

/// The k of `PREFIXk` (0 when absent, 1..=9 otherwise).
pub(crate) fn laser_id(kind: &str, prefix: &str) -> Option<u8> {
    match kind.strip_prefix(prefix)?.as_bytes() {
        [] => Some(0),
        [d @ b'1'..=b'9'] => Some(d - b'0'),
        _ => None,
    }
}

/// A cursor over a line's tokens; errors say which field failed.
pub(crate) struct Fields<'a, 'b> {
    tokens: &'b [&'a str],
    next: usize,
}

impl<'a, 'b> Fields<'a, 'b> {
    /// A cursor after the message name.
    pub(crate) fn new(tokens: &'b [&'a str]) -> Self {
        Self { tokens, next: 1 }
    }

    fn token(&mut self, what: &str) -> Result<&'a str, String> {
        let t = self
            .tokens
            .get(self.next)
            .ok_or_else(|| format!("line ends before {what} (field {})", self.next))?;
        self.next += 1;
        Ok(t)
    }

    fn any_f64(&mut self, what: &str) -> Result<f64, String> {
        let t = self.token(what)?;
        t.parse::<f64>()
            .map_err(|_| format!("{what} {t:?} is not a number (field {})", self.next - 1))
    }

    fn f64(&mut self, what: &str) -> Result<f64, String> {
        let v = self.any_f64(what)?;
        if !v.is_finite() {
            return Err(format!("{what} is not finite (field {})", self.next - 1));
        }
        Ok(v)
    }

    fn pose(&mut self, what: &str) -> Result<Pose2, String> {
        Ok(Pose2::new(
            self.f64(what)?,
            self.f64(what)?,
            self.f64(what)?,
        ))
    }

    /// A count followed by that many numbers (non-finite allowed: a range may be `inf`).
    /// The count is checked against the tokens left before anything is allocated.
    fn values(&mut self, what: &str) -> Result<Vec<f32>, String> {
        let t = self.token(what)?;
        let n: usize = t
            .parse()
            .map_err(|_| format!("count of {what} {t:?} is not a count"))?;
        let left = self.tokens.len().saturating_sub(self.next);
        if n > left {
            return Err(format!("{n} {what} announced, only {left} fields left"));
        }
        (0..n)
            .map(|_| self.any_f64(what).map(|v| v as f32))
            .collect()
    }

    /// The closing `ipc_timestamp [host logger_timestamp]`, and nothing after it.
    fn stamps(&mut self) -> Result<(f64, Option<String>, Option<f64>), String> {
        let time = self.f64("ipc_timestamp")?;
        match self.tokens.len().saturating_sub(self.next) {
            0 => Ok((time, None, None)),
            2 => {
                let host = self.token("host")?.to_string();
                Ok((time, Some(host), Some(self.f64("logger_timestamp")?)))
            }
            n => Err(format!(
                "{n} fields after ipc_timestamp, expected `host logger_timestamp` or none"
            )),
        }
    }
}

/// Parses the rest of a `FLASER` line.
pub(crate) fn parse_flaser(f: &mut Fields<'_, '_>, line: usize) -> Result<CarmenLaser, String> {
    let ranges = f.values("ranges")?;
    let laser_pose = f.pose("x y theta")?;
    let robot_pose = f.pose("odom_x odom_y odom_theta")?;
    let (time_s, host, logger_time_s) = f.stamps()?;
    // 180° field of view from -90°: an odd count has a beam at each end.
    let n = ranges.len();
    let gaps = if n % 2 == 1 { n - 1 } else { n };
    Ok(CarmenLaser {
        source: LaserSource::Flaser,
        line,
        start_angle: -std::f64::consts::FRAC_PI_2,
        angular_resolution: if gaps > 0 {
            std::f64::consts::PI / gaps as f64
        } else {
            0.0
        },
        max_range: FLASER_MAX_RANGE_M,
        ranges,
        laser_pose: Some(laser_pose),
        robot_pose: Some(robot_pose),
        time_s,
        host,
        logger_time_s,
    })
}

/// Parses the rest of a `RAWLASERk` or `ROBOTLASERk` line.
pub(crate) fn parse_new_laser(
    f: &mut Fields<'_, '_>,
    kind: &str,
    line: usize,
) -> Result<CarmenLaser, String> {
    f.f64("laser_type")?;
    let start_angle = f.f64("start_angle")?;
    f.f64("field_of_view")?;
    let angular_resolution = f.f64("angular_resolution")?;
    let max_range = f.f64("maximum_range")?;
    f.f64("accuracy")?;
    f.f64("remission_mode")?;
    let ranges = f.values("ranges")?;
    f.values("remissions")?;
    let robot = laser_id(kind, "ROBOTLASER");
    let (source, poses) = match robot {
        Some(id) => {
            let poses = (f.pose("laser pose")?, f.pose("robot pose")?);
            for what in [
                "tv",
                "rv",
                "forward_safety_dist",
                "side_safety_dist",
                "turn_axis",
            ] {
                f.f64(what)?;
            }
            (LaserSource::RobotLaser { id }, Some(poses))
        }
        None => (
            LaserSource::RawLaser {
                id: laser_id(kind, "RAWLASER").unwrap_or(0),
            },
            None,
        ),
    };
    let (time_s, host, logger_time_s) = f.stamps()?;
    Ok(CarmenLaser {
        source,
        line,
        start_angle,
        angular_resolution,
        max_range,
        ranges,
        laser_pose: poses.map(|p| p.0),
        robot_pose: poses.map(|p| p.1),
        time_s,
        host,
        logger_time_s,
    })
}

/// Parses the rest of an `ODOM` line.
pub(crate) fn parse_odom(f: &mut Fields<'_, '_>, line: usize) -> Result<CarmenOdom, String> {
    let pose = f.pose("x y theta")?;
    let (tv, rv, accel) = (f.f64("tv")?, f.f64("rv")?, f.f64("accel")?);
    let (time_s, host, logger_time_s) = f.stamps()?;
    Ok(CarmenOdom {
        line,
        pose,
        tv,
        rv,
        accel,
        time_s,
        host,
        logger_time_s,
    })
}

#[cfg(test)]
mod tests {
    use crate::replay::carmen::{parse_carmen, read_carmen};

    #[test]
    fn errors_name_file_line_and_field() {
        let err = |text: &str| parse_carmen(text, "x.log").unwrap_err().to_string();
        assert_eq!(
            err("ODOM 1 2\n"),
            "x.log:1: ODOM: line ends before x y theta (field 3)"
        );
        assert_eq!(
            err("# c\nODOM 1 2 q 0 0 0 1\n"),
            "x.log:2: ODOM: x y theta \"q\" is not a number (field 3)"
        );
        assert_eq!(
            err("FLASER 999999999999 1 2\n"),
            "x.log:1: FLASER: 999999999999 ranges announced, only 2 fields left"
        );
        assert_eq!(
            err("FLASER -1 1\n"),
            "x.log:1: FLASER: count of ranges \"-1\" is not a count"
        );
        assert_eq!(
            err("ODOM 1 2 3 0 0 0 5 h\n"),
            "x.log:1: ODOM: 1 fields after ipc_timestamp, expected `host logger_timestamp` or none"
        );
        assert_eq!(
            err("ODOM 1 2 inf 0 0 0 5\n"),
            "x.log:1: ODOM: x y theta is not finite (field 3)"
        );
        assert!(
            read_carmen("/nonexistent/x.log")
                .unwrap_err()
                .to_string()
                .starts_with("/nonexistent/x.log: ")
        );
    }
}

//! TUM trajectory files: one row `t x y z qx qy qz qw` per pose, t in seconds, the
//! heading as a quaternion about z (`qz = sin θ/2`, `qw = cos θ/2`), as read by the TUM
//! RGB-D benchmark tools and `evo`. Fixed decimals keep files byte-identical across
//! runs that compute the same numbers.

use std::fmt::Write as _;
use std::path::Path;

use crate::geometry::{Pose2, StampedPose, wrap_angle};

/// Formats a trajectory as TUM text.
pub fn format_tum(track: &[StampedPose]) -> String {
    let mut s = String::with_capacity(track.len() * 80);
    for p in track {
        let h = 0.5 * p.pose.theta;
        let _ = writeln!(
            s,
            "{:.6} {:.6} {:.6} 0.000000 0.000000 0.000000 {:.6} {:.6}",
            p.t,
            p.pose.x,
            p.pose.y,
            h.sin(),
            h.cos()
        );
    }
    s
}

/// Writes a trajectory to `path`.
pub fn write_tum(path: &Path, track: &[StampedPose]) -> std::io::Result<()> {
    std::fs::write(path, format_tum(track))
}

/// Reads a TUM trajectory (the heading from the quaternion's z and w); the error names
/// the file and line.
pub fn read_tum(path: &Path) -> Result<Vec<StampedPose>, String> {
    let text = crate::core::text_file::read_to_string(path)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    parse_tum(&text, &path.display().to_string())
}

/// Parses TUM trajectory text; `file` names it in errors, with the line.
pub fn parse_tum(text: &str, file: &str) -> Result<Vec<StampedPose>, String> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let v: Result<Vec<f64>, _> = line.split_whitespace().map(str::parse::<f64>).collect();
        match v {
            Ok(v) if v.len() == 8 => out.push(StampedPose {
                t: v[0],
                pose: Pose2::new(v[1], v[2], wrap_angle(2.0 * v[6].atan2(v[7]))),
            }),
            _ => {
                return Err(format!(
                    "{file}:{}: expected 8 numbers `t x y z qx qy qz qw`",
                    n + 1
                ));
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn row_format_and_round_trip() {
        let track = [StampedPose {
            t: 1.5,
            pose: Pose2::new(1.0, -2.0, std::f64::consts::FRAC_PI_2),
        }];
        let s = format_tum(&track);
        assert_eq!(
            s,
            "1.500000 1.000000 -2.000000 0.000000 0.000000 0.000000 0.707107 0.707107\n"
        );
        let dir = std::env::temp_dir().join(format!("botlab_tum_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("t.tum");
        write_tum(&f, &track).unwrap();
        let back = read_tum(&f).unwrap();
        assert!((back[0].pose.theta - std::f64::consts::FRAC_PI_2).abs() < 1e-5);
        std::fs::write(&f, "1 2 3\n").unwrap();
        assert!(read_tum(&f).unwrap_err().contains(":1:"));
    }
}

//! The MBot course's lidar message `lidar_t` (channel LIDAR) and its conversion to the
//! stack's [`Scan`].
//!
//! Layout and fingerprint: `../shared/data/README.md`, "LCM event log format", and
//! `assets/lcmtypes/lidar_t.lcm`: `utime`, `num_ranges`, then the arrays `ranges`,
//! `thetas`, `times`, `intensities`, each `num_ranges` long. The lidar turns clockwise
//! (a beam's world angle is `theta - thetas[i]`), so its robot-frame counter-clockwise
//! angle is `-thetas[i]` (see `sensor`).

use crate::geometry::wrap_angle;
use crate::lcm::codec::{
    DecodeError, Decoder, Encoder, LcmMessage, seconds_to_utime as micros,
    utime_to_seconds as seconds,
};
use crate::sensor::{Beam, Scan};

/// One beam of a `lidar_t`: the four arrays of the message, taken index by index (so
/// their lengths cannot disagree).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LidarRay {
    /// Range in metres (`ranges[i]`).
    pub range: f32,
    /// Angle in radians, clockwise from the robot's x axis (`thetas[i]`).
    pub theta: f32,
    /// When the beam was taken, µs (`times[i]`).
    pub time: i64,
    /// Return intensity (`intensities[i]`).
    pub intensity: f32,
}

/// `lidar_t`: one lidar turn (channel LIDAR). On the wire: `utime`, `num_ranges`, then
/// the arrays `ranges`, `thetas`, `times`, `intensities`, each `num_ranges` long.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LidarMsg {
    /// µs, recording clock.
    pub utime: i64,
    /// The beams in measurement order.
    pub rays: Vec<LidarRay>,
}

/// Bytes one ray takes over the four arrays.
const RAY_BYTES: usize = 4 + 4 + 8 + 4;

impl LcmMessage for LidarMsg {
    const TYPE_NAME: &'static str = "lidar_t";
    const FINGERPRINT: u64 = 0x89dc_5b87_9a50_56cf;

    fn decode_members(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        let utime = d.i64()?;
        let n = d.count("num_ranges", RAY_BYTES)?;
        let ranges = d.array(n, Decoder::f32)?;
        let thetas = d.array(n, Decoder::f32)?;
        let times = d.array(n, Decoder::i64)?;
        let intensities = d.array(n, Decoder::f32)?;
        let rays = (ranges.iter().zip(&thetas).zip(&times).zip(&intensities))
            .map(|(((&range, &theta), &time), &intensity)| LidarRay {
                range,
                theta,
                time,
                intensity,
            })
            .collect();
        Ok(Self { utime, rays })
    }

    fn encode_members(&self, out: &mut Vec<u8>) {
        out.put(&self.utime.to_be_bytes());
        let rays = &self.rays[..out.put_count(self.rays.len())];
        rays.iter().for_each(|r| out.put(&r.range.to_be_bytes()));
        rays.iter().for_each(|r| out.put(&r.theta.to_be_bytes()));
        rays.iter().for_each(|r| out.put(&r.time.to_be_bytes()));
        rays.iter()
            .for_each(|r| out.put(&r.intensity.to_be_bytes()));
    }
}

impl LidarMsg {
    /// The scan in the stack's convention: time `utime`, each beam at robot-frame angle
    /// `wrap(-theta)` and offset `times[i] - utime`. Every ray is kept; dropping short
    /// beams (the course drops <= 0.15 m) is the consumer's choice.
    pub fn to_scan(&self) -> Scan {
        let beams = self
            .rays
            .iter()
            .map(|r| Beam {
                range_m: r.range,
                angle_rad: wrap_angle(-f64::from(r.theta)) as f32,
                dt_s: (r.time.wrapping_sub(self.utime) as f64 * 1e-6) as f32,
            })
            .collect();
        Scan {
            time_s: seconds(self.utime),
            beams,
        }
    }

    /// [`Self::to_scan`] for a driver whose thetas turn counter-clockwise (the 2024
    /// MBot's): each beam at robot-frame angle `wrap(theta)`.
    pub fn to_scan_counter_clockwise(&self) -> Scan {
        let mut scan = self.to_scan();
        for b in &mut scan.beams {
            b.angle_rad = wrap_angle(-f64::from(b.angle_rad)) as f32;
        }
        scan
    }

    /// A message from a scan, in the course's convention (`thetas` clockwise in
    /// [0, 2π)); intensities are 0.
    pub fn from_scan(scan: &Scan) -> Self {
        let utime = micros(scan.time_s);
        let rays = scan
            .beams
            .iter()
            .map(|b| LidarRay {
                range: b.range_m,
                theta: (-f64::from(b.angle_rad)).rem_euclid(std::f64::consts::TAU) as f32,
                time: utime.wrapping_add(micros(f64::from(b.dt_s))),
                intensity: 0.0,
            })
            .collect();
        Self { utime, rays }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lidar_round_trip_and_scan_convention() {
        let ray = |range, theta, time| LidarRay {
            range,
            theta,
            time,
            intensity: 0.0,
        };
        let m = LidarMsg {
            utime: 1_000_000,
            rays: vec![ray(1.5, 0.0, 1_000_000), ray(2.0, 1.0, 1_000_500)],
        };
        let b = m.encode();
        assert_eq!(b.len(), 8 + 8 + 4 + 2 * RAY_BYTES);
        assert_eq!(&b[16..20], &[0, 0, 0, 2]);
        assert_eq!(
            &b[20..28],
            &[0x3f, 0xc0, 0, 0, 0x40, 0, 0, 0],
            "ranges array first"
        );
        assert_eq!(LidarMsg::decode(&b).unwrap(), m);
        let scan = m.to_scan();
        assert_eq!(scan.time_s, 1.0);
        assert_eq!(
            (scan.beams[1].range_m, scan.beams[1].angle_rad),
            (2.0, -1.0)
        );
        assert!((scan.beams[1].dt_s - 0.0005).abs() < 1e-9);
        assert_eq!(
            LidarMsg::from_scan(&scan),
            m,
            "back to the course convention"
        );
        let left = Scan {
            time_s: 0.0,
            beams: vec![Beam {
                range_m: 1.0,
                angle_rad: 1.0,
                dt_s: 0.0,
            }],
        };
        assert_eq!(
            LidarMsg::from_scan(&left).rays[0].theta,
            (std::f64::consts::TAU - 1.0) as f32
        );
    }

    #[test]
    fn lidar_damage_is_reported() {
        let mut b = LidarMsg {
            utime: 5,
            rays: vec![LidarRay::default(); 3],
        }
        .encode();
        b.truncate(b.len() - 1);
        assert!(matches!(
            LidarMsg::decode(&b),
            Err(DecodeError::CountTooLarge {
                count: 3,
                needed: 60,
                remaining: 59,
                ..
            })
        ));
        b[16..20].copy_from_slice(&(-1i32).to_be_bytes());
        assert!(matches!(
            LidarMsg::decode(&b),
            Err(DecodeError::NegativeCount {
                count: -1,
                offset: 16,
                ..
            })
        ));
        b[0] ^= 1;
        assert_eq!(
            LidarMsg::decode(&b).unwrap_err().to_string(),
            "lidar_t: wrong fingerprint 0x88dc5b879a5056cf, expected 0x89dc5b879a5056cf"
        );
    }
}

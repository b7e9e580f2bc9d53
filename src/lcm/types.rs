//! The MBot course's pose, actuator and IMU LCM messages: `pose_xyt_t` / `odometry_t`,
//! `mbot_motor_command_t`, `mbot_encoder_t`, `mbot_imu_t`, `timestamp_t`,
//! and their conversion to the stack's own types.
//!
//! Layouts and fingerprints: `../shared/data/README.md`, "LCM event log format"; the
//! definitions are `assets/lcmtypes/*.lcm` (their fingerprints are recomputed from those
//! files in `lcm_fingerprint`'s tests). Times: `utime` is µs on the recording clock and
//! becomes seconds as `utime * 1e-6`. `lidar_t` is in `lcm_lidar`.

use crate::geometry::{Pose2, StampedPose, wrap_angle};
use crate::lcm::codec::{
    DecodeError, Decoder, Encoder, LcmMessage, seconds_to_utime as micros,
    utime_to_seconds as seconds,
};
use crate::sensor::Odometry;

/// `pose_xyt_t` (and `odometry_t`, which has the same members and fingerprint): channels
/// TRUE_POSE, SLAM_POSE, ODOMETRY.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PoseMsg {
    /// µs, recording clock.
    pub utime: i64,
    /// Metres.
    pub x: f32,
    /// Metres.
    pub y: f32,
    /// Radians, counter-clockwise.
    pub theta: f32,
}

impl LcmMessage for PoseMsg {
    const TYPE_NAME: &'static str = "pose_xyt_t";
    const FINGERPRINT: u64 = 0x1f31_7af1_2462_76ac;

    fn decode_members(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        Ok(Self {
            utime: d.i64()?,
            x: d.f32()?,
            y: d.f32()?,
            theta: d.f32()?,
        })
    }

    fn encode_members(&self, out: &mut Vec<u8>) {
        out.put(&self.utime.to_be_bytes());
        for v in [self.x, self.y, self.theta] {
            out.put(&v.to_be_bytes());
        }
    }
}

impl PoseMsg {
    /// The pose in seconds and metres, heading wrapped.
    pub fn to_stamped(&self) -> StampedPose {
        StampedPose {
            t: seconds(self.utime),
            pose: Pose2::new(
                f64::from(self.x),
                f64::from(self.y),
                wrap_angle(f64::from(self.theta)),
            ),
        }
    }

    /// The message as odometry with its heading as received (not wrapped), for the
    /// plausibility gate to judge.
    pub fn to_odometry_raw(&self) -> Odometry {
        Odometry {
            time_s: seconds(self.utime),
            pose: Pose2::new(f64::from(self.x), f64::from(self.y), f64::from(self.theta)),
        }
    }

    /// The pose as a dead-reckoning sample (for the ODOMETRY channel).
    pub fn to_odometry(&self) -> Odometry {
        let s = self.to_stamped();
        Odometry {
            time_s: s.t,
            pose: s.pose,
        }
    }

    /// A message from a stamped pose (time rounded to the µs, values to f32).
    pub fn from_stamped(p: &StampedPose) -> Self {
        Self {
            utime: micros(p.t),
            x: p.pose.x as f32,
            y: p.pose.y as f32,
            theta: p.pose.theta as f32,
        }
    }
}

/// `mbot_motor_command_t`: a velocity command (channel MBOT_MOTOR_COMMAND).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotorCommandMsg {
    /// µs.
    pub utime: i64,
    /// Forward speed, m/s.
    pub trans_v: f32,
    /// Turn rate, rad/s, counter-clockwise.
    pub angular_v: f32,
}

impl LcmMessage for MotorCommandMsg {
    const TYPE_NAME: &'static str = "mbot_motor_command_t";
    const FINGERPRINT: u64 = 0xe817_386d_f0c4_05a3;

    fn decode_members(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        Ok(Self {
            utime: d.i64()?,
            trans_v: d.f32()?,
            angular_v: d.f32()?,
        })
    }

    fn encode_members(&self, out: &mut Vec<u8>) {
        out.put(&self.utime.to_be_bytes());
        out.put(&self.trans_v.to_be_bytes());
        out.put(&self.angular_v.to_be_bytes());
    }
}

/// `mbot_encoder_t`: wheel encoder counts (channel MBOT_ENCODERS).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EncoderMsg {
    /// µs.
    pub utime: i64,
    /// Cumulative left ticks.
    pub leftticks: i64,
    /// Cumulative right ticks.
    pub rightticks: i64,
    /// Left ticks since the previous message.
    pub left_delta: i16,
    /// Right ticks since the previous message.
    pub right_delta: i16,
}

impl LcmMessage for EncoderMsg {
    const TYPE_NAME: &'static str = "mbot_encoder_t";
    const FINGERPRINT: u64 = 0xa8b0_4e85_ffa9_d1d1;

    fn decode_members(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        Ok(Self {
            utime: d.i64()?,
            leftticks: d.i64()?,
            rightticks: d.i64()?,
            left_delta: d.i16()?,
            right_delta: d.i16()?,
        })
    }

    fn encode_members(&self, out: &mut Vec<u8>) {
        for v in [self.utime, self.leftticks, self.rightticks] {
            out.put(&v.to_be_bytes());
        }
        out.put(&self.left_delta.to_be_bytes());
        out.put(&self.right_delta.to_be_bytes());
    }
}

/// `mbot_imu_t`: one IMU sample (channel MBOT_IMU).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImuMsg {
    /// µs.
    pub utime: i64,
    /// Angular rates.
    pub gyro: [f32; 3],
    /// Accelerations.
    pub accel: [f32; 3],
    /// Magnetic field.
    pub mag: [f32; 3],
    /// Tait-Bryan angles.
    pub tb_angles: [f32; 3],
    /// Temperature.
    pub temp: f32,
}

impl LcmMessage for ImuMsg {
    const TYPE_NAME: &'static str = "mbot_imu_t";
    const FINGERPRINT: u64 = 0x5d3f_1ec7_4214_2382;

    fn decode_members(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        let utime = d.i64()?;
        let mut v3 = || -> Result<[f32; 3], DecodeError> { Ok([d.f32()?, d.f32()?, d.f32()?]) };
        let (gyro, accel, mag, tb_angles) = (v3()?, v3()?, v3()?, v3()?);
        Ok(Self {
            utime,
            gyro,
            accel,
            mag,
            tb_angles,
            temp: d.f32()?,
        })
    }

    fn encode_members(&self, out: &mut Vec<u8>) {
        out.put(&self.utime.to_be_bytes());
        for v in [self.gyro, self.accel, self.mag, self.tb_angles]
            .iter()
            .flatten()
            .chain([&self.temp])
        {
            out.put(&v.to_be_bytes());
        }
    }
}

/// `timestamp_t`: a clock-sync message (channel MBOT_TIMESYNC).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TimestampMsg {
    /// µs.
    pub utime: i64,
}

impl LcmMessage for TimestampMsg {
    const TYPE_NAME: &'static str = "timestamp_t";
    const FINGERPRINT: u64 = 0x4d0d_41c1_f105_b12f;

    fn decode_members(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        Ok(Self { utime: d.i64()? })
    }

    fn encode_members(&self, out: &mut Vec<u8>) {
        out.put(&self.utime.to_be_bytes());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pose_exact_bytes_and_round_trip() {
        let m = PoseMsg {
            utime: 0x0102,
            x: 1.0,
            y: -2.0,
            theta: 0.5,
        };
        let b = m.encode();
        #[rustfmt::skip]
        assert_eq!(b, [
            0x1f, 0x31, 0x7a, 0xf1, 0x24, 0x62, 0x76, 0xac, 0, 0, 0, 0, 0, 0, 0x01, 0x02,
            0x3f, 0x80, 0, 0, 0xc0, 0, 0, 0, 0x3f, 0, 0, 0,
        ]);
        assert_eq!(PoseMsg::decode(&b).unwrap(), m);
        let s = m.to_stamped();
        assert_eq!((s.t, s.pose), (258e-6, Pose2::new(1.0, -2.0, 0.5)));
        assert_eq!(PoseMsg::from_stamped(&s), m);
    }

    #[test]
    fn small_types_round_trip() {
        let c = MotorCommandMsg {
            utime: -1,
            trans_v: 0.25,
            angular_v: -0.5,
        };
        assert_eq!(MotorCommandMsg::decode(&c.encode()).unwrap(), c);
        assert_eq!(c.encode().len(), 24);
        let e = EncoderMsg {
            utime: 3,
            leftticks: -40,
            rightticks: 41,
            left_delta: -2,
            right_delta: 7,
        };
        assert_eq!(&e.encode()[32..], &[0xff, 0xfe, 0, 7]);
        assert_eq!(EncoderMsg::decode(&e.encode()).unwrap(), e);
        let i = ImuMsg {
            utime: 9,
            gyro: [1.0, 2.0, 3.0],
            accel: [4.0; 3],
            mag: [5.0; 3],
            tb_angles: [6.0; 3],
            temp: 7.0,
        };
        assert_eq!(i.encode().len(), 68);
        assert_eq!(ImuMsg::decode(&i.encode()).unwrap(), i);
        let t = TimestampMsg { utime: 42 };
        assert_eq!(TimestampMsg::decode(&t.encode()).unwrap(), t);
        assert!(matches!(
            TimestampMsg::decode(&c.encode()),
            Err(DecodeError::WrongFingerprint { .. })
        ));
        assert!(matches!(
            PoseMsg::decode(&t.encode()[..10]),
            Err(DecodeError::WrongFingerprint { .. })
        ));
        assert!(matches!(
            TimestampMsg::decode(&t.encode()[..10]),
            Err(DecodeError::Truncated { offset: 8, .. })
        ));
    }
}

//! The messages the MBot control board (LCM-era firmware) sends and accepts: packed
//! little-endian C structs, one per topic id, as pure encode/decode functions.
//!
//! Spec: `../shared/docs/hardware-protocols.md` §1.3 (topic ids) and §1.4 (layouts).
//! Every payload has the fixed size of its struct; the board `memcpy`s what it gets,
//! so [`BoardMessage::encode_payload`] always produces exactly that size and
//! [`BoardMessage::decode`] refuses any other. Only the topics of [`Topic`] exist here:
//! an unknown id can neither be decoded nor sent (the C lookup would crash on it).
//! The topic table is `mbot_topics`.
//! Array index = motor slot; on the Classic 0 = left, 1 = right, 2 unused.

use super::mbot_frame::{FrameError, encode_frame};
pub use super::mbot_topics::Topic;

/// `pose2D_t`: µs, metres, radians in (−π, π].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose2D {
    /// µs, Pi clock.
    pub utime: i64,
    /// m.
    pub x: f32,
    /// m.
    pub y: f32,
    /// rad, CCW.
    pub theta: f32,
}

/// `twist2D_t`: body velocities.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Twist2D {
    /// µs.
    pub utime: i64,
    /// m/s forward.
    pub vx: f32,
    /// m/s left (0 on a differential drive).
    pub vy: f32,
    /// rad/s CCW.
    pub wz: f32,
}

/// `mbot_encoders_t`: raw counts (not polarity-corrected).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Encoders {
    /// µs.
    pub utime: i64,
    /// Cumulative counts per slot.
    pub ticks: [i64; 3],
    /// Counts since the previous loop.
    pub delta_ticks: [i32; 3],
    /// µs since the previous loop.
    pub delta_time: i32,
}

/// `mbot_imu_t`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Imu {
    /// µs.
    pub utime: i64,
    /// rad/s.
    pub gyro: [f32; 3],
    /// m/s².
    pub accel: [f32; 3],
    /// µT.
    pub mag: [f32; 3],
    /// Roll, pitch, yaw, rad.
    pub angles_rpy: [f32; 3],
    /// Orientation quaternion w, x, y, z.
    pub angles_quat: [f32; 4],
    /// Never filled by the firmware.
    pub temp: f32,
}

/// `mbot_motor_pwm_t`: duties −1..1.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotorPwm {
    /// µs.
    pub utime: i64,
    /// Duty per slot.
    pub pwm: [f32; 3],
}

/// `mbot_motor_vel_t`: wheel speeds after the gearbox, rad/s, each in its motor's frame
/// (the Classic's right motor is mirrored: forward is left > 0, right < 0).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotorVel {
    /// µs.
    pub utime: i64,
    /// rad/s per slot.
    pub velocity: [f32; 3],
}

/// `mbot_analog_t`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Analog {
    /// µs.
    pub utime: i64,
    /// 12-bit ADC counts.
    pub raw: [i16; 4],
    /// Volts (channel 3: battery, divider applied).
    pub volts: [f32; 4],
}

/// One board message of a known topic.
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(missing_docs)]
pub enum BoardMessage {
    Timesync { utime: i64 },
    Odometry(Pose2D),
    OdometryReset(Pose2D),
    VelCmd(Twist2D),
    Imu(Imu),
    Encoders(Encoders),
    EncodersReset(Encoders),
    AnalogIn(Analog),
    MotorPwmCmd(MotorPwm),
    MotorVelCmd(MotorVel),
    MotorVel(MotorVel),
    MotorPwm(MotorPwm),
    Vel(Twist2D),
}

/// A payload that is not a message.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum MessageError {
    /// No such topic on the board.
    #[error("unknown topic id {0}")]
    UnknownTopic(u16),
    /// The payload is not the size of the topic's struct.
    #[error("topic {topic:?}: payload of {got} bytes, expected {expected}")]
    WrongSize {
        /// The topic.
        topic: Topic,
        /// Bytes received.
        got: usize,
        /// The struct's size.
        expected: usize,
    },
}

/// Little-endian reads from a payload of checked size.
struct Le<'a>(&'a [u8]);

impl Le<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let (head, rest) = self.0.split_at(N);
        self.0 = rest;
        head.try_into().expect("split_at gave N bytes")
    }
    fn i64(&mut self) -> i64 {
        i64::from_le_bytes(self.take())
    }
    fn i32(&mut self) -> i32 {
        i32::from_le_bytes(self.take())
    }
    fn i16(&mut self) -> i16 {
        i16::from_le_bytes(self.take())
    }
    fn f32(&mut self) -> f32 {
        f32::from_le_bytes(self.take())
    }
    fn f32s<const N: usize>(&mut self) -> [f32; N] {
        std::array::from_fn(|_| self.f32())
    }
}

fn put_f32s(out: &mut Vec<u8>, v: &[f32]) {
    v.iter()
        .for_each(|x| out.extend_from_slice(&x.to_le_bytes()));
}

impl Pose2D {
    fn read(r: &mut Le<'_>) -> Self {
        Self {
            utime: r.i64(),
            x: r.f32(),
            y: r.f32(),
            theta: r.f32(),
        }
    }
    fn write(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.utime.to_le_bytes());
        put_f32s(out, &[self.x, self.y, self.theta]);
    }
}

impl Twist2D {
    fn read(r: &mut Le<'_>) -> Self {
        Self {
            utime: r.i64(),
            vx: r.f32(),
            vy: r.f32(),
            wz: r.f32(),
        }
    }
    fn write(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.utime.to_le_bytes());
        put_f32s(out, &[self.vx, self.vy, self.wz]);
    }
}

impl Encoders {
    fn read(r: &mut Le<'_>) -> Self {
        Self {
            utime: r.i64(),
            ticks: [r.i64(), r.i64(), r.i64()],
            delta_ticks: [r.i32(), r.i32(), r.i32()],
            delta_time: r.i32(),
        }
    }
    fn write(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.utime.to_le_bytes());
        self.ticks
            .iter()
            .for_each(|t| out.extend_from_slice(&t.to_le_bytes()));
        self.delta_ticks
            .iter()
            .for_each(|t| out.extend_from_slice(&t.to_le_bytes()));
        out.extend_from_slice(&self.delta_time.to_le_bytes());
    }
}

impl BoardMessage {
    /// The message's topic.
    pub fn topic(&self) -> Topic {
        match self {
            Self::Timesync { .. } => Topic::Timesync,
            Self::Odometry(_) => Topic::Odometry,
            Self::OdometryReset(_) => Topic::OdometryReset,
            Self::VelCmd(_) => Topic::VelCmd,
            Self::Imu(_) => Topic::Imu,
            Self::Encoders(_) => Topic::Encoders,
            Self::EncodersReset(_) => Topic::EncodersReset,
            Self::AnalogIn(_) => Topic::AnalogIn,
            Self::MotorPwmCmd(_) => Topic::MotorPwmCmd,
            Self::MotorVelCmd(_) => Topic::MotorVelCmd,
            Self::MotorVel(_) => Topic::MotorVel,
            Self::MotorPwm(_) => Topic::MotorPwm,
            Self::Vel(_) => Topic::Vel,
        }
    }

    /// The message's `utime`, µs.
    pub fn utime(&self) -> i64 {
        match self {
            Self::Timesync { utime } => *utime,
            Self::Odometry(p) | Self::OdometryReset(p) => p.utime,
            Self::VelCmd(t) | Self::Vel(t) => t.utime,
            Self::Imu(m) => m.utime,
            Self::Encoders(e) | Self::EncodersReset(e) => e.utime,
            Self::AnalogIn(a) => a.utime,
            Self::MotorPwmCmd(m) | Self::MotorPwm(m) => m.utime,
            Self::MotorVelCmd(m) | Self::MotorVel(m) => m.utime,
        }
    }

    /// The packed struct image (exactly [`Topic::payload_len`] bytes).
    pub fn encode_payload(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.topic().payload_len());
        match self {
            Self::Timesync { utime } => out.extend_from_slice(&utime.to_le_bytes()),
            Self::Odometry(p) | Self::OdometryReset(p) => p.write(&mut out),
            Self::VelCmd(t) | Self::Vel(t) => t.write(&mut out),
            Self::Imu(m) => {
                out.extend_from_slice(&m.utime.to_le_bytes());
                for v in [&m.gyro[..], &m.accel, &m.mag, &m.angles_rpy, &m.angles_quat] {
                    put_f32s(&mut out, v);
                }
                put_f32s(&mut out, &[m.temp]);
            }
            Self::Encoders(e) | Self::EncodersReset(e) => e.write(&mut out),
            Self::AnalogIn(a) => {
                out.extend_from_slice(&a.utime.to_le_bytes());
                a.raw
                    .iter()
                    .for_each(|r| out.extend_from_slice(&r.to_le_bytes()));
                put_f32s(&mut out, &a.volts);
            }
            Self::MotorPwmCmd(m) | Self::MotorPwm(m) => {
                out.extend_from_slice(&m.utime.to_le_bytes());
                put_f32s(&mut out, &m.pwm);
            }
            Self::MotorVelCmd(m) | Self::MotorVel(m) => {
                out.extend_from_slice(&m.utime.to_le_bytes());
                put_f32s(&mut out, &m.velocity);
            }
        }
        debug_assert_eq!(out.len(), self.topic().payload_len());
        out
    }

    /// The whole packet for the serial port.
    pub fn encode_frame(&self) -> Vec<u8> {
        encode_frame(self.topic().id(), &self.encode_payload())
            .unwrap_or_else(|e: FrameError| unreachable!("every topic fits the framing: {e}"))
    }

    /// Decodes the payload of a packet of topic id `topic`.
    pub fn decode(topic: u16, payload: &[u8]) -> Result<Self, MessageError> {
        let t = Topic::from_id(topic).ok_or(MessageError::UnknownTopic(topic))?;
        if payload.len() != t.payload_len() {
            return Err(MessageError::WrongSize {
                topic: t,
                got: payload.len(),
                expected: t.payload_len(),
            });
        }
        let r = &mut Le(payload);
        Ok(match t {
            Topic::Timesync => Self::Timesync { utime: r.i64() },
            Topic::Odometry => Self::Odometry(Pose2D::read(r)),
            Topic::OdometryReset => Self::OdometryReset(Pose2D::read(r)),
            Topic::VelCmd => Self::VelCmd(Twist2D::read(r)),
            Topic::Vel => Self::Vel(Twist2D::read(r)),
            Topic::Imu => Self::Imu(Imu {
                utime: r.i64(),
                gyro: r.f32s(),
                accel: r.f32s(),
                mag: r.f32s(),
                angles_rpy: r.f32s(),
                angles_quat: r.f32s(),
                temp: r.f32(),
            }),
            Topic::Encoders => Self::Encoders(Encoders::read(r)),
            Topic::EncodersReset => Self::EncodersReset(Encoders::read(r)),
            Topic::AnalogIn => Self::AnalogIn(Analog {
                utime: r.i64(),
                raw: [r.i16(), r.i16(), r.i16(), r.i16()],
                volts: r.f32s(),
            }),
            Topic::MotorPwmCmd => Self::MotorPwmCmd(MotorPwm {
                utime: r.i64(),
                pwm: r.f32s(),
            }),
            Topic::MotorPwm => Self::MotorPwm(MotorPwm {
                utime: r.i64(),
                pwm: r.f32s(),
            }),
            Topic::MotorVelCmd => Self::MotorVelCmd(MotorVel {
                utime: r.i64(),
                velocity: r.f32s(),
            }),
            Topic::MotorVel => Self::MotorVel(MotorVel {
                utime: r.i64(),
                velocity: r.f32s(),
            }),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hardware::mbot_frame::{Frame, FrameDecoder};

    /// One message of every topic, with distinct non-trivial values.
    pub(crate) fn one_of_each() -> Vec<BoardMessage> {
        let pose = Pose2D {
            utime: -5,
            x: 1.5,
            y: -2.25,
            theta: 3.0,
        };
        let twist = Twist2D {
            utime: 7,
            vx: 0.25,
            vy: -0.0,
            wz: -1.5,
        };
        let enc = Encoders {
            utime: 1 << 40,
            ticks: [-3744, 1 << 33, 0],
            delta_ticks: [-7, 12, i32::MIN],
            delta_time: 4000,
        };
        let imu = Imu {
            utime: 9,
            gyro: [0.1, 0.2, 0.3],
            accel: [0.0, 0.0, 9.81],
            mag: [20.0, -5.0, 40.0],
            angles_rpy: [0.01, -0.02, 3.1],
            angles_quat: [1.0, 0.0, 0.0, 0.0],
            temp: 0.0,
        };
        let vel = MotorVel {
            utime: 11,
            velocity: [1.0, -1.0, 0.0],
        };
        let pwm = MotorPwm {
            utime: 12,
            pwm: [0.5, -0.5, 0.0],
        };
        let analog = Analog {
            utime: 13,
            raw: [0, 100, -1, 4095],
            volts: [0.0, 0.07, 0.0, 11.9],
        };
        vec![
            BoardMessage::Timesync {
                utime: 1_700_000_000_000_000,
            },
            BoardMessage::Odometry(pose),
            BoardMessage::OdometryReset(pose),
            BoardMessage::VelCmd(twist),
            BoardMessage::Imu(imu),
            BoardMessage::Encoders(enc),
            BoardMessage::EncodersReset(enc),
            BoardMessage::AnalogIn(analog),
            BoardMessage::MotorPwmCmd(pwm),
            BoardMessage::MotorVelCmd(vel),
            BoardMessage::MotorVel(vel),
            BoardMessage::MotorPwm(pwm),
            BoardMessage::Vel(twist),
        ]
    }

    #[test]
    fn velocity_vectors_from_the_document() {
        let cmd = BoardMessage::VelCmd(Twist2D {
            utime: 0,
            vx: 0.25,
            vy: 0.0,
            wz: 0.5,
        });
        let mut want = vec![0xff, 0xfe, 0x14, 0x00, 0xeb, 0xd6, 0x00];
        want.extend([0; 8]);
        want.extend([
            0x00, 0x00, 0x80, 0x3e, 0, 0, 0, 0, 0x00, 0x00, 0x00, 0x3f, 0x2c,
        ]);
        assert_eq!(cmd.encode_frame(), want);
        let motor = BoardMessage::MotorVelCmd(MotorVel {
            utime: 0,
            velocity: [1.0, -1.0, 0.0],
        });
        let mut want = vec![0xff, 0xfe, 0x14, 0x00, 0xeb, 0xe7, 0x00];
        want.extend([0; 8]);
        want.extend([
            0x00, 0x00, 0x80, 0x3f, 0x00, 0x00, 0x80, 0xbf, 0, 0, 0, 0, 0x1a,
        ]);
        assert_eq!(motor.encode_frame(), want);
    }

    #[test]
    fn every_message_round_trips_through_the_framing() {
        let msgs = one_of_each();
        assert_eq!(msgs.len(), Topic::ALL.len(), "one per topic");
        let stream: Vec<u8> = msgs.iter().flat_map(|m| m.encode_frame()).collect();
        // The document's packet sizes: 16, 28 … 84, 56, 40.
        for m in &msgs {
            assert_eq!(m.encode_frame().len(), m.topic().payload_len() + 8, "{m:?}");
        }
        let mut frames: Vec<Frame> = Vec::new();
        FrameDecoder::new().push(&stream, &mut frames);
        let back: Vec<BoardMessage> = frames
            .iter()
            .map(|f| BoardMessage::decode(f.topic, &f.payload).unwrap())
            .collect();
        assert_eq!(back, msgs);
        assert_eq!(msgs[5].utime(), 1 << 40);
    }

    #[test]
    fn unknown_topics_and_wrong_sizes_are_refused() {
        assert_eq!(
            BoardMessage::decode(236, &[0; 20]),
            Err(MessageError::UnknownTopic(236))
        );
        assert_eq!(
            BoardMessage::decode(210, &[0; 19]),
            Err(MessageError::WrongSize {
                topic: Topic::Odometry,
                got: 19,
                expected: 20
            })
        );
        assert_eq!(Topic::from_id(234), Some(Topic::Vel));
        assert_eq!(Topic::Imu.channel(), "MBOT_IMU");
    }
}

//! Which course message type each LCM channel carries, and decoding an event by its
//! channel.
//!
//! The channel table is the README's (`../shared/data/README.md`, "LCM event log
//! format"). Channels of other programs (LCM_SELF_TEST, PATH_RECIEVED,
//! LCM_TUNNEL_INTROSPECT, ...) have no course type and are left to the caller to count.

use crate::lcm::codec::{DecodeError, LcmMessage};
use crate::lcm::lidar::LidarMsg;
use crate::lcm::slam_types::{OccupancyGridMsg, ParticlesMsg, RobotPathMsg};
use crate::lcm::types::{EncoderMsg, ImuMsg, MotorCommandMsg, PoseMsg, TimestampMsg};

/// A decoded message of a known course channel.
#[derive(Clone, Debug, PartialEq)]
pub enum CourseMessage {
    /// LIDAR.
    Lidar(LidarMsg),
    /// ODOMETRY (dead reckoning; `odometry_t`).
    Odometry(PoseMsg),
    /// TRUE_POSE (motion capture).
    TruePose(PoseMsg),
    /// SLAM_POSE.
    SlamPose(PoseMsg),
    /// SLAM_MAP.
    SlamMap(OccupancyGridMsg),
    /// SLAM_PARTICLES.
    SlamParticles(ParticlesMsg),
    /// CONTROLLER_PATH.
    ControllerPath(RobotPathMsg),
    /// MBOT_MOTOR_COMMAND.
    MotorCommand(MotorCommandMsg),
    /// MBOT_ENCODERS.
    Encoders(EncoderMsg),
    /// MBOT_IMU.
    Imu(ImuMsg),
    /// MBOT_TIMESYNC.
    Timesync(TimestampMsg),
}

/// The course channels and their LCM type names, in the README's order.
pub const COURSE_CHANNELS: [(&str, &str); 11] = [
    ("LIDAR", LidarMsg::TYPE_NAME),
    ("ODOMETRY", "odometry_t"),
    ("TRUE_POSE", PoseMsg::TYPE_NAME),
    ("SLAM_POSE", PoseMsg::TYPE_NAME),
    ("MBOT_MOTOR_COMMAND", MotorCommandMsg::TYPE_NAME),
    ("MBOT_ENCODERS", EncoderMsg::TYPE_NAME),
    ("MBOT_IMU", ImuMsg::TYPE_NAME),
    ("MBOT_TIMESYNC", TimestampMsg::TYPE_NAME),
    ("SLAM_MAP", OccupancyGridMsg::TYPE_NAME),
    ("SLAM_PARTICLES", ParticlesMsg::TYPE_NAME),
    ("CONTROLLER_PATH", RobotPathMsg::TYPE_NAME),
];

impl CourseMessage {
    /// Decodes `data` as the type `channel` carries; `None` for a channel with no course
    /// type.
    pub fn decode(channel: &str, data: &[u8]) -> Option<Result<Self, DecodeError>> {
        use CourseMessage as M;
        Some(match channel {
            "LIDAR" => LidarMsg::decode(data).map(M::Lidar),
            "ODOMETRY" => PoseMsg::decode(data).map(M::Odometry),
            "TRUE_POSE" => PoseMsg::decode(data).map(M::TruePose),
            "SLAM_POSE" => PoseMsg::decode(data).map(M::SlamPose),
            "SLAM_MAP" => OccupancyGridMsg::decode(data).map(M::SlamMap),
            "SLAM_PARTICLES" => ParticlesMsg::decode(data).map(M::SlamParticles),
            "CONTROLLER_PATH" => RobotPathMsg::decode(data).map(M::ControllerPath),
            "MBOT_MOTOR_COMMAND" => MotorCommandMsg::decode(data).map(M::MotorCommand),
            "MBOT_ENCODERS" => EncoderMsg::decode(data).map(M::Encoders),
            "MBOT_IMU" => ImuMsg::decode(data).map(M::Imu),
            "MBOT_TIMESYNC" => TimestampMsg::decode(data).map(M::Timesync),
            _ => return None,
        })
    }

    /// The message's `utime` (µs, recording clock): match channels by this, not by the
    /// event timestamp (README, "Conventions of the course code").
    pub fn utime(&self) -> i64 {
        match self {
            Self::Lidar(m) => m.utime,
            Self::Odometry(m) | Self::TruePose(m) | Self::SlamPose(m) => m.utime,
            Self::SlamMap(m) => m.utime,
            Self::SlamParticles(m) => m.utime,
            Self::ControllerPath(m) => m.utime,
            Self::MotorCommand(m) => m.utime,
            Self::Encoders(m) => m.utime,
            Self::Imu(m) => m.utime,
            Self::Timesync(m) => m.utime,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decodes_by_channel() {
        let pose = PoseMsg {
            utime: 5,
            x: 1.0,
            y: 2.0,
            theta: 3.0,
        };
        let b = pose.encode();
        assert_eq!(
            CourseMessage::decode("TRUE_POSE", &b),
            Some(Ok(CourseMessage::TruePose(pose)))
        );
        assert_eq!(
            CourseMessage::decode("ODOMETRY", &b)
                .unwrap()
                .unwrap()
                .utime(),
            5
        );
        assert_eq!(CourseMessage::decode("LCM_SELF_TEST", &b), None);
        assert!(matches!(
            CourseMessage::decode("LIDAR", &b),
            Some(Err(DecodeError::WrongFingerprint { .. }))
        ));
        for (channel, _) in COURSE_CHANNELS {
            assert!(
                CourseMessage::decode(channel, &[]).is_some(),
                "{channel} is decoded"
            );
        }
    }
}

//! The 2024 MBot's LCM types that have no 2021 counterpart with the same bytes:
//! `twist2D_t`, `slam_status_t`, `mbot_slam_reset_t`, `planner_request_t`,
//! `mbot_message_received_t` and `exploration_status_t` (package `mbot_lcm_msgs`).
//! `pose2D_t`, `path2D_t`, `lidar_t`, `occupancy_grid_t` and `particles_t` encode as
//! the 2021 types do, so [`PoseMsg`] and the others serve both generations.
//!
//! Layouts and fingerprints: `../shared/docs/mbot-stack-2024.md`, sections 1.3-1.4;
//! the definitions are `assets/lcmtypes/mbot2024/*.lcm`, whose fingerprints the tests
//! recompute.

use crate::lcm::codec::{DecodeError, Decoder, Encoder, LcmMessage};
use crate::lcm::types::PoseMsg;

/// SLAM modes as `slam_status_t` and `mbot_slam_reset_t` carry them (section 3).
pub mod slam_mode {
    /// Not known, or not valid.
    pub const INVALID: i32 = -1;
    /// Mapping from poses given on SLAM_POSE.
    pub const MAPPING_ONLY: i32 = 0;
    /// Dead reckoning only.
    pub const ACTION_ONLY: i32 = 1;
    /// Localization on a map that stays.
    pub const LOCALIZATION_ONLY: i32 = 2;
    /// Localize on the map being built, then update it.
    pub const FULL_SLAM: i32 = 3;
    /// No SLAM running.
    pub const IDLE: i32 = 99;
}

/// `twist2D_t`: a velocity command (MBOT_VEL_CMD) or the measured velocity (MBOT_VEL).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TwistMsg {
    /// µs, wall clock.
    pub utime: i64,
    /// Forward, m/s.
    pub vx: f32,
    /// To the left, m/s (0 on the differential MBot, which ignores it).
    pub vy: f32,
    /// Counter-clockwise, rad/s.
    pub wz: f32,
}

impl LcmMessage for TwistMsg {
    const TYPE_NAME: &'static str = "twist2D_t";
    const FINGERPRINT: u64 = 0x85d7_2aee_8352_3195;

    fn decode_members(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        Ok(Self {
            utime: d.i64()?,
            vx: d.f32()?,
            vy: d.f32()?,
            wz: d.f32()?,
        })
    }

    fn encode_members(&self, out: &mut Vec<u8>) {
        out.put(&self.utime.to_be_bytes());
        for v in [self.vx, self.vy, self.wz] {
            out.put(&v.to_be_bytes());
        }
    }
}

/// `slam_status_t`: SLAM's mode and the map file in use (SLAM_STATUS).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SlamStatusMsg {
    /// µs, wall clock.
    pub utime: i64,
    /// One of [`slam_mode`].
    pub slam_mode: i32,
    /// The map file in use.
    pub map_path: String,
}

impl LcmMessage for SlamStatusMsg {
    const TYPE_NAME: &'static str = "slam_status_t";
    const FINGERPRINT: u64 = 0xa45a_83d6_c1ab_3dd6;

    fn decode_members(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        Ok(Self {
            utime: d.i64()?,
            slam_mode: d.i32()?,
            map_path: d.string("map_path")?,
        })
    }

    fn encode_members(&self, out: &mut Vec<u8>) {
        out.put(&self.utime.to_be_bytes());
        out.put(&self.slam_mode.to_be_bytes());
        out.put_string(&self.map_path);
    }
}

/// `mbot_slam_reset_t`: a request to switch SLAM's mode (MBOT_SYSTEM_RESET).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SlamResetMsg {
    /// µs, wall clock.
    pub utime: i64,
    /// The mode asked for, one of [`slam_mode`].
    pub slam_mode: i32,
    /// The map file to use.
    pub slam_map_location: String,
    /// Keep the current pose (else start from the origin).
    pub retain_pose: bool,
}

impl LcmMessage for SlamResetMsg {
    const TYPE_NAME: &'static str = "mbot_slam_reset_t";
    const FINGERPRINT: u64 = 0x41b5_99f3_92e6_d5c1;

    fn decode_members(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        Ok(Self {
            utime: d.i64()?,
            slam_mode: d.i32()?,
            slam_map_location: d.string("slam_map_location")?,
            retain_pose: d.boolean()?,
        })
    }

    fn encode_members(&self, out: &mut Vec<u8>) {
        out.put(&self.utime.to_be_bytes());
        out.put(&self.slam_mode.to_be_bytes());
        out.put_string(&self.slam_map_location);
        out.put(&[u8::from(self.retain_pose)]);
    }
}

/// `planner_request_t`: a goal to plan to (PATH_REQUEST).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlannerRequestMsg {
    /// µs.
    pub utime: i64,
    /// The goal (metres, as mbot_gui sends it).
    pub goal: PoseMsg,
    /// A* (true) or a straight two-pose path (false).
    pub require_plan: bool,
}

impl LcmMessage for PlannerRequestMsg {
    const TYPE_NAME: &'static str = "planner_request_t";
    const FINGERPRINT: u64 = 0xf0e8_bae3_80b1_d5fa;

    fn decode_members(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        Ok(Self {
            utime: d.i64()?,
            goal: PoseMsg::decode_members(d)?,
            require_plan: d.boolean()?,
        })
    }

    fn encode_members(&self, out: &mut Vec<u8>) {
        out.put(&self.utime.to_be_bytes());
        self.goal.encode_members(out);
        out.put(&[u8::from(self.require_plan)]);
    }
}

/// `mbot_message_received_t`: the confirmation of a path (MSG_CONFIRM).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MessageReceivedMsg {
    /// µs, when confirmed.
    pub utime: i64,
    /// The confirmed message's `utime`.
    pub creation_time: i64,
    /// The confirmed message's channel.
    pub channel: String,
}

impl LcmMessage for MessageReceivedMsg {
    const TYPE_NAME: &'static str = "mbot_message_received_t";
    const FINGERPRINT: u64 = 0x1eae_5c60_80a6_edc7;

    fn decode_members(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        Ok(Self {
            utime: d.i64()?,
            creation_time: d.i64()?,
            channel: d.string("channel")?,
        })
    }

    fn encode_members(&self, out: &mut Vec<u8>) {
        out.put(&self.utime.to_be_bytes());
        out.put(&self.creation_time.to_be_bytes());
        out.put_string(&self.channel);
    }
}

/// `exploration_status_t` (2024: no team number): the explorer's state and status
/// (EXPLORATION_STATUS).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ExplorationStatusMsg {
    /// µs.
    pub utime: i64,
    /// STATE_* (0 initializing, 1 exploring map, 2 returning home, 3 completed
    /// exploration, 4 failed exploration).
    pub state: i8,
    /// STATUS_* (0 in progress, 1 complete, 2 failed).
    pub status: i8,
}

impl LcmMessage for ExplorationStatusMsg {
    const TYPE_NAME: &'static str = "exploration_status_t";
    const FINGERPRINT: u64 = 0x046a_c193_1976_4a5d;

    fn decode_members(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        Ok(Self {
            utime: d.i64()?,
            state: d.i8()?,
            status: d.i8()?,
        })
    }

    fn encode_members(&self, out: &mut Vec<u8>) {
        out.put(&self.utime.to_be_bytes());
        out.put(&[self.state as u8, self.status as u8]);
    }
}

impl ExplorationStatusMsg {
    /// The 2021 `exploration_status_t` (fingerprint 0x8d980c012cd857c6: `int64_t
    /// utime; int32_t team_number; int8_t state; int8_t status`), team 0.
    pub fn encode_2021(&self) -> Vec<u8> {
        let mut out = Vec::new();
        out.put(&0x8d98_0c01_2cd8_57c6u64.to_be_bytes());
        out.put(&self.utime.to_be_bytes());
        out.put(&0i32.to_be_bytes());
        out.put(&[self.state as u8, self.status as u8]);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reset_encodes_as_the_document_shows() {
        // Section 1.1: mode 2, path `current.map`: utime, 00000002, 0000000c, the text,
        // a NUL, then 00.
        let m = SlamResetMsg {
            utime: 7,
            slam_mode: 2,
            slam_map_location: "current.map".into(),
            retain_pose: false,
        };
        let b = m.encode();
        assert_eq!(&b[..8], &SlamResetMsg::FINGERPRINT.to_be_bytes());
        let body = &b[8..];
        assert_eq!(&body[..8], &7i64.to_be_bytes());
        assert_eq!(&body[8..16], &[0, 0, 0, 2, 0, 0, 0, 0x0c]);
        assert_eq!(&body[16..27], b"current.map");
        assert_eq!(&body[27..], &[0, 0]);
        assert_eq!(SlamResetMsg::decode(&b).unwrap(), m);
    }

    #[test]
    fn every_type_round_trips_and_sizes_match() {
        let t = TwistMsg {
            utime: 1,
            vx: 0.5,
            vy: 0.0,
            wz: -1.0,
        };
        assert_eq!(t.encode().len(), 28);
        assert_eq!(TwistMsg::decode(&t.encode()).unwrap(), t);
        let s = SlamStatusMsg {
            utime: 2,
            slam_mode: slam_mode::IDLE,
            map_path: "/home/mbot/current.map".into(),
        };
        assert_eq!(SlamStatusMsg::decode(&s.encode()).unwrap(), s);
        let p = PlannerRequestMsg {
            utime: 3,
            goal: PoseMsg {
                utime: 0,
                x: 1.0,
                y: -2.0,
                theta: 0.0,
            },
            require_plan: true,
        };
        assert_eq!(PlannerRequestMsg::decode(&p.encode()).unwrap(), p);
        let c = MessageReceivedMsg {
            utime: 4,
            creation_time: 3,
            channel: "CONTROLLER_PATH".into(),
        };
        assert_eq!(MessageReceivedMsg::decode(&c.encode()).unwrap(), c);
        let e = ExplorationStatusMsg {
            utime: 5,
            state: 3,
            status: 1,
        };
        assert_eq!(ExplorationStatusMsg::decode(&e.encode()).unwrap(), e);
        // A pose is not a twist, and a truncated reset is an error.
        assert!(TwistMsg::decode(&PoseMsg::default().encode()).is_err());
        let r = SlamResetMsg::default().encode();
        assert!(SlamResetMsg::decode(&r[..r.len() - 1]).is_err());
    }
}

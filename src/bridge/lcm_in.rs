//! What another program's LCM message asks of the run ([`Act`]), by profile: a path on
//! CONTROLLER_PATH (botgui's and mbot_gui's clicks, the Python API's `drive_path`), a
//! goal on PATH_REQUEST, a mode switch on MBOT_SYSTEM_RESET, a velocity command on
//! MBOT_VEL_CMD (2024) or MBOT_MOTOR_COMMAND (2021).

use super::publish::Act;
use crate::lcm::codec::{DecodeError, LcmMessage};
use crate::lcm::mbot2024::{PlannerRequestMsg, SlamResetMsg, TwistMsg};
use crate::lcm::profile::LcmProfile;
use crate::lcm::slam_types::RobotPathMsg;
use crate::lcm::types::MotorCommandMsg;

/// A message's request, and for a path its `utime` (MSG_CONFIRM echoes it); `None` for
/// a channel the profile does not listen to.
pub fn act_of(
    profile: LcmProfile,
    channel: &str,
    payload: &[u8],
) -> Option<Result<(Act, Option<i64>), DecodeError>> {
    let path = |p: RobotPathMsg| {
        let poses = p
            .path
            .iter()
            .map(|q| (f64::from(q.x), f64::from(q.y), f64::from(q.theta)))
            .collect();
        (Act::FollowPath(poses), Some(p.utime))
    };
    Some(match (profile, channel) {
        (_, "CONTROLLER_PATH") => RobotPathMsg::decode(payload).map(path),
        (LcmProfile::Y2024, "PATH_REQUEST") => PlannerRequestMsg::decode(payload).map(|r| {
            let act = Act::PlanTo {
                x: r.goal.x.into(),
                y: r.goal.y.into(),
                require_plan: r.require_plan,
            };
            (act, None)
        }),
        (LcmProfile::Y2024, "MBOT_SYSTEM_RESET") => SlamResetMsg::decode(payload).map(|r| {
            let act = Act::Reset {
                slam_mode: r.slam_mode,
                retain_pose: r.retain_pose,
            };
            (act, None)
        }),
        (LcmProfile::Y2024, "MBOT_VEL_CMD") => TwistMsg::decode(payload).map(|t| {
            let act = Act::Drive {
                vx: t.vx.into(),
                wz: t.wz.into(),
            };
            (act, None)
        }),
        (LcmProfile::Y2021, "MBOT_MOTOR_COMMAND") => MotorCommandMsg::decode(payload).map(|m| {
            let act = Act::Drive {
                vx: m.trans_v.into(),
                wz: m.angular_v.into(),
            };
            (act, None)
        }),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lcm::types::PoseMsg;

    #[test]
    fn each_profile_reads_its_own_channels() {
        let path = RobotPathMsg {
            utime: 77,
            path: vec![
                PoseMsg::default(),
                PoseMsg {
                    x: 1.0,
                    ..Default::default()
                },
            ],
        };
        let (act, utime) = act_of(LcmProfile::Y2021, "CONTROLLER_PATH", &path.encode())
            .unwrap()
            .unwrap();
        assert_eq!(act, Act::FollowPath(vec![(0.0, 0.0, 0.0), (1.0, 0.0, 0.0)]));
        assert_eq!(utime, Some(77));
        let twist = TwistMsg {
            utime: 1,
            vx: 0.2,
            vy: 0.0,
            wz: 0.5,
        };
        assert_eq!(
            act_of(LcmProfile::Y2024, "MBOT_VEL_CMD", &twist.encode())
                .unwrap()
                .unwrap()
                .0,
            Act::Drive {
                vx: f64::from(0.2f32),
                wz: 0.5
            }
        );
        assert!(act_of(LcmProfile::Y2021, "MBOT_VEL_CMD", &twist.encode()).is_none());
        let cmd = MotorCommandMsg {
            utime: 1,
            trans_v: 0.1,
            angular_v: -0.3,
        };
        assert!(
            act_of(LcmProfile::Y2021, "MBOT_MOTOR_COMMAND", &cmd.encode())
                .unwrap()
                .is_ok()
        );
        // A twist on the 2021 command channel is another type: an error, not a drive.
        assert!(
            act_of(LcmProfile::Y2021, "MBOT_MOTOR_COMMAND", &twist.encode())
                .unwrap()
                .is_err()
        );
        let reset = SlamResetMsg {
            utime: 1,
            slam_mode: 2,
            slam_map_location: "current.map".into(),
            retain_pose: true,
        };
        assert_eq!(
            act_of(LcmProfile::Y2024, "MBOT_SYSTEM_RESET", &reset.encode())
                .unwrap()
                .unwrap()
                .0,
            Act::Reset {
                slam_mode: 2,
                retain_pose: true
            }
        );
    }
}

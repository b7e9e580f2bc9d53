//! The two generations of the MBot's LCM software (`../shared/docs/mbot-stack-2024.md`,
//! sections 1-2 and the 2021 contrasts): which channels and types botlab publishes and
//! listens to, and their conventions.

/// An LCM generation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum LcmProfile {
    /// The 2024 software (mbot_gui, mbot_bridge, the stock serial server and lidar
    /// driver): MBOT_ODOMETRY, MBOT_VEL_CMD (`twist2D_t`), SLAM_STATUS,
    /// MBOT_SYSTEM_RESET, PATH_REQUEST, MSG_CONFIRM; lidar thetas counter-clockwise;
    /// every utime the wall clock.
    #[default]
    #[value(name = "2024")]
    Y2024,
    /// The 2021 course code (botgui): ODOMETRY (`odometry_t`), MBOT_MOTOR_COMMAND,
    /// lidar thetas clockwise, utimes on the run's own clock.
    #[value(name = "2021")]
    Y2021,
}

impl LcmProfile {
    /// The channels botlab listens to in this generation.
    pub fn listened(self) -> &'static [&'static str] {
        match self {
            Self::Y2024 => &[
                "CONTROLLER_PATH",
                "PATH_REQUEST",
                "MBOT_SYSTEM_RESET",
                "MBOT_VEL_CMD",
            ],
            Self::Y2021 => &["CONTROLLER_PATH", "MBOT_MOTOR_COMMAND"],
        }
    }
}

impl LcmProfile {
    /// The generation of a log holding `channels`: 2024 when it has MBOT_ODOMETRY and
    /// no ODOMETRY, 2021 otherwise.
    pub fn of_log<'a>(channels: impl IntoIterator<Item = &'a str>) -> Self {
        let (mut odometry, mut mbot_odometry) = (false, false);
        for c in channels {
            odometry |= c == "ODOMETRY";
            mbot_odometry |= c == "MBOT_ODOMETRY";
        }
        if mbot_odometry && !odometry {
            Self::Y2024
        } else {
            Self::Y2021
        }
    }

    /// The 2021 course channel whose type `channel` of this generation carries
    /// (`pose2D_t` and `pose_xyt_t` share one layout and fingerprint), or `None` for a
    /// channel whose type is this generation's own (the 2024 IMU, encoders and motor
    /// messages).
    pub fn course_channel(self, channel: &str) -> Option<&str> {
        match (self, channel) {
            (Self::Y2021, c) => Some(c),
            (Self::Y2024, "MBOT_ODOMETRY") => Some("ODOMETRY"),
            (Self::Y2024, "ODOMETRY" | "MBOT_IMU" | "MBOT_ENCODERS" | "MBOT_MOTOR_COMMAND") => None,
            (Self::Y2024, c) => Some(c),
        }
    }

    /// True when this generation's lidar thetas turn counter-clockwise.
    pub fn thetas_counter_clockwise(self) -> bool {
        self == Self::Y2024
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn logs_are_told_apart_by_their_odometry_channel() {
        assert_eq!(
            LcmProfile::of_log(["LIDAR", "MBOT_ODOMETRY", "SLAM_STATUS"]),
            LcmProfile::Y2024
        );
        assert_eq!(LcmProfile::of_log(["LIDAR", "ODOMETRY"]), LcmProfile::Y2021);
        assert_eq!(
            LcmProfile::of_log(["ODOMETRY", "MBOT_ODOMETRY"]),
            LcmProfile::Y2021
        );
        let y = LcmProfile::Y2024;
        assert_eq!(y.course_channel("MBOT_ODOMETRY"), Some("ODOMETRY"));
        assert_eq!(y.course_channel("MBOT_IMU"), None);
        assert_eq!(y.course_channel("LIDAR"), Some("LIDAR"));
        assert_eq!(
            LcmProfile::Y2021.course_channel("MBOT_IMU"),
            Some("MBOT_IMU")
        );
    }
}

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

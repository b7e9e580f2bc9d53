//! The MBot control board's topic ids, payload sizes and LCM channel names
//! (`../shared/docs/hardware-protocols.md` §1.3; firmware `src/mbot_channels.h`, which
//! must match the bridge's `lcm_config.h`).

/// The board's topics (firmware `src/mbot_channels.h`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Topic {
    /// 201, Pi→Pico, `timestamp_t`.
    Timesync,
    /// 210, Pico→Pi, `pose2D_t`.
    Odometry,
    /// 211, Pi→Pico, `pose2D_t`.
    OdometryReset,
    /// 214, Pi→Pico, `twist2D_t`.
    VelCmd,
    /// 220, Pico→Pi, `mbot_imu_t`.
    Imu,
    /// 221, Pico→Pi, `mbot_encoders_t`.
    Encoders,
    /// 222, Pi→Pico, `mbot_encoders_t`.
    EncodersReset,
    /// 223, Pico→Pi, `mbot_analog_t`.
    AnalogIn,
    /// 230, Pi→Pico, `mbot_motor_pwm_t`.
    MotorPwmCmd,
    /// 231, Pi→Pico, `mbot_motor_vel_t`.
    MotorVelCmd,
    /// 232, Pico→Pi, `mbot_motor_vel_t`.
    MotorVel,
    /// 233, Pico→Pi, `mbot_motor_pwm_t`.
    MotorPwm,
    /// 234, Pico→Pi, `twist2D_t`.
    Vel,
}

impl Topic {
    /// Every topic, by id.
    pub const ALL: [Topic; 13] = [
        Topic::Timesync,
        Topic::Odometry,
        Topic::OdometryReset,
        Topic::VelCmd,
        Topic::Imu,
        Topic::Encoders,
        Topic::EncodersReset,
        Topic::AnalogIn,
        Topic::MotorPwmCmd,
        Topic::MotorVelCmd,
        Topic::MotorVel,
        Topic::MotorPwm,
        Topic::Vel,
    ];

    /// The topic id on the wire.
    pub fn id(self) -> u16 {
        match self {
            Topic::Timesync => 201,
            Topic::Odometry => 210,
            Topic::OdometryReset => 211,
            Topic::VelCmd => 214,
            Topic::Imu => 220,
            Topic::Encoders => 221,
            Topic::EncodersReset => 222,
            Topic::AnalogIn => 223,
            Topic::MotorPwmCmd => 230,
            Topic::MotorVelCmd => 231,
            Topic::MotorVel => 232,
            Topic::MotorPwm => 233,
            Topic::Vel => 234,
        }
    }

    /// The topic of an id, if the board has it.
    pub fn from_id(id: u16) -> Option<Self> {
        Self::ALL.into_iter().find(|t| t.id() == id)
    }

    /// Size of the topic's struct, bytes.
    pub fn payload_len(self) -> usize {
        match self {
            Topic::Timesync => 8,
            Topic::Imu => 76,
            Topic::Encoders | Topic::EncodersReset => 48,
            Topic::AnalogIn => 32,
            _ => 20,
        }
    }

    /// The LCM channel the stock bridge republishes it on (`MBOT_…`).
    pub fn channel(self) -> &'static str {
        match self {
            Topic::Timesync => "MBOT_TIMESYNC",
            Topic::Odometry => "MBOT_ODOMETRY",
            Topic::OdometryReset => "MBOT_ODOMETRY_RESET",
            Topic::VelCmd => "MBOT_VEL_CMD",
            Topic::Imu => "MBOT_IMU",
            Topic::Encoders => "MBOT_ENCODERS",
            Topic::EncodersReset => "MBOT_ENCODERS_RESET",
            Topic::AnalogIn => "MBOT_ANALOG_IN",
            Topic::MotorPwmCmd => "MBOT_MOTOR_PWM_CMD",
            Topic::MotorVelCmd => "MBOT_MOTOR_VEL_CMD",
            Topic::MotorVel => "MBOT_MOTOR_VEL",
            Topic::MotorPwm => "MBOT_MOTOR_PWM",
            Topic::Vel => "MBOT_VEL",
        }
    }
}

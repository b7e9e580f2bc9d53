//! A fake MBot control board on a pseudo-terminal, behaving as the protocol document
//! (§1.5) says the LCM-era firmware does:
//! - nothing is published before the first MBOT_TIMESYNC;
//! - after more than 1 s without one, the motors stop and publishing stops until the
//!   next (commands do not feed this watchdog);
//! - the last command is latched (body velocity, per-wheel velocity or PWM), passed
//!   through a first-order filter of 4 loop periods, and drives the world's robot;
//! - every loop it publishes, in order, MBOT_ENCODERS, MBOT_ODOMETRY, MBOT_IMU,
//!   MBOT_VEL, MBOT_MOTOR_VEL, MBOT_ANALOG_IN, MBOT_MOTOR_PWM, stamped
//!   `utime = last timesync + time since it`;
//! - MBOT_ODOMETRY_RESET sets the published pose.
//!
//! Test controls: a fraction of outgoing packets can be corrupted (one random byte
//! XORed), the port can be unplugged for a while (the firmware keeps running), and
//! checksum-valid absurd odometry packets can be injected ([`AbsurdOdometry`]), each
//! right after a loop's genuine MBOT_ODOMETRY.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use super::pty::{PlugEvent, Socket};
use super::world::WorldHandle;
use crate::geometry::Pose2;
use crate::hardware::mbot_frame::{Frame, FrameDecoder};
use crate::hardware::mbot_messages::{
    Analog, BoardMessage, Encoders, Imu, MotorPwm, MotorVel, Pose2D, Twist2D,
};
use crate::hardware::safety::now_us;
use crate::sensor::VelocityCommand;

/// What the fake board saw and did, for the tests.
#[derive(Clone, Debug, Default)]
pub struct BoardLog {
    /// Unix times (s) of the timesyncs received.
    pub timesyncs: Vec<f64>,
    /// Velocity commands received: Unix time (s), vx, wz.
    pub commands: Vec<(f64, f64, f64)>,
    /// Packets published.
    pub published: u64,
    /// Packets published before any timesync (must stay 0).
    pub published_before_timesync: u64,
    /// Packets corrupted on purpose.
    pub corrupted: u64,
    /// Absurd odometry packets published, by kind.
    pub injected: Vec<AbsurdOdometry>,
    /// Times the firmware watchdog stopped the motors.
    pub motor_timeouts: u64,
    /// Unix times (s) the port was plugged in.
    pub plugs: Vec<f64>,
}

/// A checksum-valid MBOT_ODOMETRY packet no robot could send (what a corrupted packet
/// that passed both 8-bit checksums by chance looks like).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AbsurdOdometry {
    /// theta NaN, at the loop's utime.
    NanTheta,
    /// theta = -2.41e38, at the loop's utime.
    ThetaOutOfRange,
    /// x = -4,066,405 m, at the loop's utime.
    HugeX,
    /// The pose 1.1 m and 158 degrees away, at the loop's utime.
    Jump,
    /// The loop's pose, stamped 5 years ahead.
    FutureStamp,
}

impl AbsurdOdometry {
    /// Every kind.
    pub const ALL: [AbsurdOdometry; 5] = [
        AbsurdOdometry::NanTheta,
        AbsurdOdometry::ThetaOutOfRange,
        AbsurdOdometry::HugeX,
        AbsurdOdometry::Jump,
        AbsurdOdometry::FutureStamp,
    ];

    /// The genuine packet `p` made absurd.
    fn apply(self, mut p: Pose2D) -> Pose2D {
        match self {
            AbsurdOdometry::NanTheta => p.theta = f32::NAN,
            AbsurdOdometry::ThetaOutOfRange => p.theta = -2.41e38,
            AbsurdOdometry::HugeX => p.x = -4_066_405.0,
            AbsurdOdometry::Jump => {
                p.x += 1.1;
                let t = f64::from(p.theta) + 158f64.to_radians();
                p.theta = crate::geometry::wrap_angle(t) as f32;
            }
            AbsurdOdometry::FutureStamp => p.utime += 5 * 365 * 86_400 * 1_000_000,
        }
        p
    }
}

/// Test controls and the log.
#[derive(Debug, Default)]
pub struct BoardControl {
    /// Absurd odometry packets to publish, one a loop, in order.
    pub inject: Mutex<std::collections::VecDeque<AbsurdOdometry>>,
    stop: AtomicBool,
    /// Fraction of outgoing packets to corrupt, 0..1.
    pub corrupt_fraction: Mutex<f64>,
    unplug_for: Mutex<Option<Duration>>,
    /// What happened.
    pub log: Mutex<BoardLog>,
}

impl BoardControl {
    /// Unplugs the port for `d`, then plugs it in again (a new pseudo-terminal).
    pub fn unplug_for(&self, d: Duration) {
        *self.unplug_for.lock().unwrap_or_else(|e| e.into_inner()) = Some(d);
    }

    /// A copy of the log.
    pub fn log(&self) -> BoardLog {
        self.log.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    fn with_log(&self, f: impl FnOnce(&mut BoardLog)) {
        f(&mut self.log.lock().unwrap_or_else(|e| e.into_inner()));
    }
}

/// The running fake board.
pub struct FakeBoard {
    /// Controls and log.
    pub control: Arc<BoardControl>,
    handle: Option<JoinHandle<()>>,
}

impl FakeBoard {
    /// Plugs a board in at `link`, publishing at `loop_hz`, driving `world`.
    pub fn start(
        link: std::path::PathBuf,
        loop_hz: f64,
        world: WorldHandle,
        seed: u64,
    ) -> std::io::Result<Self> {
        let control = Arc::new(BoardControl::default());
        let socket = Socket::plug(link)?;
        control.with_log(|l| l.plugs.push(now_us() as f64 * 1e-6));
        let c = control.clone();
        let handle = std::thread::Builder::new()
            .name("fake-board".into())
            .spawn(move || Firmware::new(world, loop_hz, seed).run(socket, &c))?;
        Ok(Self {
            control,
            handle: Some(handle),
        })
    }
}

impl Drop for FakeBoard {
    fn drop(&mut self) {
        self.control.stop.store(true, Ordering::Release);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// The latched command.
#[derive(Clone, Copy, Debug)]
enum Latched {
    Body(VelocityCommand),
    /// Wheel speeds in each motor's frame (right mirrored), rad/s.
    Wheels([f64; 2]),
    /// Duties −1..1, as a fraction of the top wheel speed.
    Pwm([f64; 2]),
}

struct Firmware {
    world: WorldHandle,
    period: Duration,
    rng: Xoshiro256PlusPlus,
    /// Pi time − board time, µs, from the last timesync.
    offset_us: i64,
    booted: Instant,
    last_timesync: Option<Instant>,
    latched: Latched,
    applied: VelocityCommand,
    odometry_origin: (Pose2, Pose2),
    last_ticks: [i64; 2],
    last_loop_us: i64,
}

impl Firmware {
    fn new(world: WorldHandle, loop_hz: f64, seed: u64) -> Self {
        Self {
            world,
            period: Duration::from_secs_f64(1.0 / loop_hz),
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
            offset_us: 0,
            booted: Instant::now(),
            last_timesync: None,
            latched: Latched::Body(VelocityCommand::default()),
            applied: VelocityCommand::default(),
            odometry_origin: (Pose2::default(), Pose2::default()),
            last_ticks: [0; 2],
            last_loop_us: 0,
        }
    }

    fn board_us(&self) -> i64 {
        self.booted.elapsed().as_micros() as i64
    }

    fn run(mut self, mut socket: Socket, control: &BoardControl) {
        let mut decoder = FrameDecoder::new();
        let mut frames: Vec<Frame> = Vec::new();
        let mut buf = [0u8; 512];
        let mut next_loop = Instant::now();
        while !control.stop.load(Ordering::Acquire) {
            match socket.service(&control.unplug_for) {
                Some(PlugEvent::Unplugged) => decoder = FrameDecoder::new(),
                Some(PlugEvent::Plugged { plugged_at_s, .. }) => {
                    control.with_log(|l| l.plugs.push(plugged_at_s))
                }
                None => {}
            }
            match socket.device() {
                Some(p) => {
                    let n = p.read_some(&mut buf);
                    decoder.push(&buf[..n], &mut frames);
                    for f in frames.drain(..) {
                        self.receive(&f, control);
                    }
                }
                None => std::thread::sleep(Duration::from_millis(2)),
            }
            if Instant::now() >= next_loop {
                next_loop += self.period;
                let packets = self.control_loop(control);
                if let Some(p) = socket.device()
                    && !packets.is_empty()
                {
                    let frac = *control
                        .corrupt_fraction
                        .lock()
                        .unwrap_or_else(|e| e.into_inner());
                    let mut out = Vec::new();
                    for mut pkt in packets {
                        if frac > 0.0 && self.rng.random::<f64>() < frac {
                            let i = self.rng.random_range(0..pkt.len());
                            pkt[i] ^= self.rng.random_range(1..=255u8);
                            control.with_log(|l| l.corrupted += 1);
                        }
                        out.extend(pkt);
                    }
                    p.write(&out);
                }
            }
        }
    }

    fn receive(&mut self, f: &Frame, control: &BoardControl) {
        let Ok(msg) = BoardMessage::decode(f.topic, &f.payload) else {
            return;
        };
        let t = now_us() as f64 * 1e-6;
        match msg {
            BoardMessage::Timesync { utime } => {
                self.offset_us = utime - self.board_us();
                self.last_timesync = Some(Instant::now());
                control.with_log(|l| l.timesyncs.push(t));
            }
            BoardMessage::VelCmd(v) => {
                self.latched = Latched::Body(VelocityCommand {
                    linear_mps: f64::from(v.vx),
                    angular_radps: f64::from(v.wz),
                });
                control.with_log(|l| l.commands.push((t, f64::from(v.vx), f64::from(v.wz))));
            }
            BoardMessage::MotorVelCmd(m) => {
                self.latched =
                    Latched::Wheels([f64::from(m.velocity[0]), f64::from(m.velocity[1])]);
            }
            BoardMessage::MotorPwmCmd(m) => {
                self.latched = Latched::Pwm([f64::from(m.pwm[0]), f64::from(m.pwm[1])]);
            }
            BoardMessage::OdometryReset(p) => {
                let odo = self.world.lock().odometry();
                let reset = Pose2::new(f64::from(p.x), f64::from(p.y), f64::from(p.theta));
                self.odometry_origin = (odo, reset);
            }
            BoardMessage::EncodersReset(e) => {
                let mut w = self.world.lock();
                w.ticks = [e.ticks[0] as f64, e.ticks[1] as f64];
            }
            _ => {}
        }
    }

    /// The latched command as a body velocity (the Classic's kinematics, §1.5).
    fn target(&self, r: f64, b: f64, max_wheel: f64) -> VelocityCommand {
        let from_wheels = |l: f64, rr: f64| VelocityCommand {
            linear_mps: r * (l - rr) / 2.0,
            angular_radps: r * (-l - rr) / (2.0 * b),
        };
        match self.latched {
            Latched::Body(c) => c,
            Latched::Wheels([l, rr]) => from_wheels(l, rr),
            Latched::Pwm([l, rr]) => from_wheels(l * max_wheel, rr * max_wheel),
        }
    }

    /// One firmware loop: the watchdog, the filter, the world's wheels, and the
    /// packets to publish (none without comms).
    fn control_loop(&mut self, control: &BoardControl) -> Vec<Vec<u8>> {
        let comms_ok = self
            .last_timesync
            .is_some_and(|t| t.elapsed() <= Duration::from_secs(1));
        let mut w = self.world.lock();
        let robot = *w.robot();
        if !comms_ok {
            if self.applied != VelocityCommand::default() || w.command != VelocityCommand::default()
            {
                control.with_log(|l| l.motor_timeouts += 1);
            }
            self.applied = VelocityCommand::default();
            w.command = self.applied;
            return Vec::new();
        }
        let target = self.target(
            robot.wheel_radius_m,
            robot.base_radius_m,
            robot.max_wheel_speed_radps(),
        );
        // First-order low-pass, time constant 4 loop periods.
        let a = 1.0 / 5.0;
        self.applied.linear_mps += a * (target.linear_mps - self.applied.linear_mps);
        self.applied.angular_radps += a * (target.angular_radps - self.applied.angular_radps);
        w.command = self.applied;
        let utime = self.board_us() + self.offset_us;
        let (origin, reset) = self.odometry_origin;
        let pose = reset.compose(&origin.relative(&w.odometry()));
        let ticks = [w.ticks[0].round() as i64, w.ticks[1].round() as i64];
        drop(w);
        let speeds = robot.wheel_speeds(&self.applied);
        let (wl, wr) = (speeds.left_radps, -speeds.right_radps);
        let top = robot.max_wheel_speed_radps();
        let dt = if self.last_loop_us == 0 {
            0
        } else {
            utime - self.last_loop_us
        };
        self.last_loop_us = utime;
        let delta = [ticks[0] - self.last_ticks[0], ticks[1] - self.last_ticks[1]];
        self.last_ticks = ticks;
        let twist = Twist2D {
            utime,
            vx: self.applied.linear_mps as f32,
            vy: 0.0,
            wz: self.applied.angular_radps as f32,
        };
        let battery = 11.1f32;
        let odometry = Pose2D {
            utime,
            x: pose.x as f32,
            y: pose.y as f32,
            theta: pose.theta as f32,
        };
        let absurd = control
            .inject
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .pop_front();
        let mut msgs = vec![
            BoardMessage::Encoders(Encoders {
                utime,
                ticks: [ticks[0], ticks[1], 0],
                delta_ticks: [delta[0] as i32, delta[1] as i32, 0],
                delta_time: dt as i32,
            }),
            BoardMessage::Odometry(odometry),
            BoardMessage::Imu(Imu {
                utime,
                gyro: [0.0, 0.0, twist.wz],
                accel: [0.0, 0.0, 9.81],
                angles_rpy: [0.0, 0.0, pose.theta as f32],
                angles_quat: [
                    (pose.theta / 2.0).cos() as f32,
                    0.0,
                    0.0,
                    (pose.theta / 2.0).sin() as f32,
                ],
                ..Default::default()
            }),
            BoardMessage::Vel(twist),
            BoardMessage::MotorVel(MotorVel {
                utime,
                velocity: [wl as f32, wr as f32, 0.0],
            }),
            BoardMessage::AnalogIn(Analog {
                utime,
                raw: [0, 0, 0, (battery / 5.0 / 3.0 * 4096.0) as i16],
                volts: [0.0, 0.0, 0.0, battery],
            }),
            BoardMessage::MotorPwm(MotorPwm {
                utime,
                pwm: [(wl / top) as f32, (wr / top) as f32, 0.0],
            }),
        ];
        if let Some(kind) = absurd {
            msgs.insert(2, BoardMessage::Odometry(kind.apply(odometry)));
            control.with_log(|l| l.injected.push(kind));
        }
        control.with_log(|l| {
            l.published += msgs.len() as u64;
            if l.timesyncs.is_empty() {
                l.published_before_timesync += msgs.len() as u64;
            }
        });
        msgs.iter().map(BoardMessage::encode_frame).collect()
    }
}

//! The control board's thread: opens the port (and reopens it with back-off when it
//! vanishes), sends timesync at the configured rate and the watchdog-checked velocity
//! command, decodes what the board publishes into odometry for the schedule, and
//! records every received message.
//!
//! Order on every (re)open: a zero velocity first (the board latches the last command
//! it got, maybe from before the port vanished), then a timesync (the board publishes
//! nothing before one); zero velocities until the board has published on the new
//! connection, then the watchdog decides. On stop the last thing written is a zero
//! velocity.

use std::time::{Duration, Instant};

use crossbeam_channel::Sender;

use super::config::{HardwareConfig, OdometrySource};
use super::encoder_odometry::EncoderOdometry;
use super::mbot_frame::{Frame, FrameDecoder};
use super::mbot_messages::{BoardMessage, Twist2D};
use super::ports::{
    Backoff, Device, HwEvent, LinkContext, Shared, open_port, read_some, sleep_unless_stopped,
};
use super::recorder::LogItem;
use super::safety::{Hold, Watchdog, now_us};
use crate::geometry::Pose2;
use crate::lcm::codec::LcmMessage;
use crate::lcm::types::{EncoderMsg, ImuMsg, MotorCommandMsg, PoseMsg};
use crate::sensor::plausibility::PlausibilityGate;
use crate::sensor::{Odometry, VelocityCommand};

/// Re-send the (unchanged) command this often, so a board that missed one catches up.
const COMMAND_REPEAT: Duration = Duration::from_millis(100);

/// The board thread's body (start it with `ports::spawn_link`).
pub fn run_board(ctx: LinkContext) {
    BoardLink::new(ctx.cfg, ctx.shared, ctx.events, ctx.log).run()
}

struct BoardLink {
    cfg: HardwareConfig,
    shared: Shared,
    events: Sender<HwEvent>,
    log: Sender<LogItem>,
    watchdog: Watchdog,
    encoders: Option<EncoderOdometry>,
    /// Keeps implausible odometry (board or encoder) from the stack.
    gate: PlausibilityGate,
    /// The board has published on this connection (until then the robot is held: a
    /// board that was away may still latch an old command).
    heard_since_open: bool,
}

impl BoardLink {
    fn new(
        cfg: HardwareConfig,
        shared: Shared,
        events: Sender<HwEvent>,
        log: Sender<LogItem>,
    ) -> Self {
        let encoders = match cfg.odometry {
            OdometrySource::Board => None,
            OdometrySource::Encoders(e) => Some(EncoderOdometry::new(
                e,
                cfg.robot.wheel_radius_m,
                cfg.robot.base_radius_m,
            )),
        };
        let gate = PlausibilityGate::new(cfg.plausibility);
        Self {
            watchdog: Watchdog {
                timeout_us: (cfg.watchdog_timeout_s * 1e6) as i64,
            },
            cfg,
            shared,
            events,
            log,
            encoders,
            gate,
            heard_since_open: false,
        }
    }

    fn run(mut self) {
        let s = Duration::from_secs_f64;
        let mut backoff = Backoff::new(
            s(self.cfg.reopen_backoff_min_s),
            s(self.cfg.reopen_backoff_max_s),
        );
        while !self.shared.safety.stopping() {
            match open_port(&self.cfg.board_port, self.cfg.board_baud) {
                Ok(port) => {
                    self.shared.count(|c| c.board_opens += 1);
                    let _ = self.events.send(HwEvent::PortUp(Device::Board));
                    let opened = std::time::Instant::now();
                    let why = self.serve(port);
                    let _ = self.events.send(HwEvent::PortDown(Device::Board, why));
                    if !backoff.after_session(opened.elapsed(), &self.shared.safety) {
                        break;
                    }
                }
                Err(e) => {
                    let _ = self
                        .events
                        .send(HwEvent::PortDown(Device::Board, e.to_string()));
                    if !sleep_unless_stopped(backoff.next_wait(), &self.shared.safety) {
                        break;
                    }
                }
            }
        }
    }

    /// Talks to an open port until it fails or a stop is asked for; says why it ended.
    fn serve(&mut self, mut port: serialport::TTYPort) -> String {
        use std::io::Write;
        let mut decoder = FrameDecoder::new();
        let mut seen = decoder.stats;
        let mut frames: Vec<Frame> = Vec::new();
        let mut buf = [0u8; 1024];
        let mut last_sent: Option<(VelocityCommand, Instant)> = None;
        let mut last_timesync: Option<Instant> = None;
        let mut holding = None;
        self.heard_since_open = false;
        let period = Duration::from_secs_f64(self.cfg.timesync_period_s);
        loop {
            let stopping = self.shared.safety.stopping();
            let now = Instant::now();
            let t_us = now_us();
            // The command: the schedule's, unless the watchdog holds the robot, or the
            // board has not published on this connection yet.
            let hold = match self.heard_since_open {
                true => self.watchdog.check(t_us, &self.shared.safety.freshness()),
                false => Some(Hold::StaleOdometry),
            };
            if hold.is_some() && holding.is_none() {
                self.shared.count(|c| c.holds += 1);
            }
            holding = hold;
            let cmd = match hold {
                Some(_) => VelocityCommand::default(),
                None => self.clamp(self.shared.safety.command()),
            };
            let due = last_sent.is_none_or(|(c, at)| c != cmd || now - at >= COMMAND_REPEAT);
            let mut out = Vec::new();
            if due {
                out.extend(self.command_frame(cmd, t_us));
                last_sent = Some((cmd, now));
            }
            if !stopping && last_timesync.is_none_or(|at| now - at >= period) {
                out.extend(BoardMessage::Timesync { utime: t_us }.encode_frame());
                last_timesync = Some(now);
                self.shared.count(|c| c.timesyncs_sent += 1);
            }
            if !out.is_empty()
                && let Err(e) = port.write_all(&out)
            {
                break format!("write failed: {e}");
            }
            if stopping {
                let _ = port.flush();
                break "stopped".to_string();
            }
            match read_some(&mut port, &mut buf) {
                Ok(0) => {}
                Ok(n) => {
                    let arrival = now_us();
                    decoder.push(&buf[..n], &mut frames);
                    for f in frames.drain(..) {
                        self.handle(&f, arrival);
                    }
                    // Counters are cumulative over reopenings: add this read's share.
                    let st = decoder.stats;
                    self.shared.count(|c| {
                        c.board_frames += st.frames - seen.frames;
                        c.board_bad_headers += st.bad_headers - seen.bad_headers;
                        c.board_bad_checksums += st.bad_checksums - seen.bad_checksums;
                    });
                    seen = st;
                }
                Err(e) => break format!("read failed: {e}"),
            }
        }
    }

    fn clamp(&self, c: VelocityCommand) -> VelocityCommand {
        let r = &self.cfg.robot;
        let f = |v: f64, m: f64| if v.is_finite() { v.clamp(-m, m) } else { 0.0 };
        VelocityCommand {
            linear_mps: f(c.linear_mps, r.max_linear_mps),
            angular_radps: f(c.angular_radps, r.max_angular_radps),
        }
    }

    /// The MBOT_VEL_CMD packet (recorded as MBOT_MOTOR_COMMAND).
    fn command_frame(&self, cmd: VelocityCommand, t_us: i64) -> Vec<u8> {
        let twist = Twist2D {
            utime: t_us,
            vx: cmd.linear_mps as f32,
            vy: 0.0,
            wz: cmd.angular_radps as f32,
        };
        self.shared.count(|c| c.commands_sent += 1);
        self.record(
            t_us,
            "MBOT_MOTOR_COMMAND",
            MotorCommandMsg {
                utime: t_us,
                trans_v: twist.vx,
                angular_v: twist.wz,
            }
            .encode(),
        );
        BoardMessage::VelCmd(twist).encode_frame()
    }

    fn record(&self, t_us: i64, channel: &'static str, data: Vec<u8>) {
        let _ = self.log.send(LogItem {
            timestamp_us: t_us,
            channel,
            data,
        });
    }

    /// One packet from the board.
    fn handle(&mut self, f: &Frame, arrival_us: i64) {
        let msg = match BoardMessage::decode(f.topic, &f.payload) {
            Ok(m) => m,
            Err(_) => {
                self.shared.count(|c| c.board_bad_messages += 1);
                return;
            }
        };
        self.heard_since_open = true;
        let odometry = |utime: i64, pose: Pose2| Odometry {
            time_s: utime as f64 * 1e-6,
            pose,
        };
        match msg {
            BoardMessage::Odometry(p) => {
                let pm = PoseMsg {
                    utime: p.utime,
                    x: p.x,
                    y: p.y,
                    theta: p.theta,
                };
                if self.encoders.is_none() {
                    // Recorded as received; a packet that passed both 8-bit checksums by
                    // chance may still carry NaN, a heading out of range, a jump or a
                    // stamp years away, which must not reach the filter (nor count as
                    // fresh odometry): the gate decides, replay gates the log the same.
                    self.record(arrival_us, "ODOMETRY", pm.encode());
                    if self.gated(&pm.to_odometry_raw(), arrival_us) {
                        self.feed(pm.to_odometry(), arrival_us);
                    }
                } else {
                    self.record(arrival_us, "MBOT_ODOMETRY", pm.encode());
                }
            }
            BoardMessage::Encoders(e) => {
                let sat = |d: i32| d.clamp(i32::from(i16::MIN), i32::from(i16::MAX)) as i16;
                let em = EncoderMsg {
                    utime: e.utime,
                    leftticks: e.ticks[0],
                    rightticks: e.ticks[1],
                    left_delta: sat(e.delta_ticks[0]),
                    right_delta: sat(e.delta_ticks[1]),
                };
                self.record(arrival_us, "MBOT_ENCODERS", em.encode());
                if let Some(enc) = &mut self.encoders {
                    // Integrated only when the gate passes the result: an absurd count
                    // must not move the dead reckoning either.
                    let before = enc.clone();
                    let pose = enc.update([e.ticks[0], e.ticks[1]]);
                    let o = odometry(e.utime, pose);
                    if !self.gated(&o, arrival_us) {
                        self.encoders = Some(before);
                        return;
                    }
                    self.record(
                        arrival_us,
                        "ODOMETRY",
                        PoseMsg::from_stamped(&crate::geometry::StampedPose { t: o.time_s, pose })
                            .encode(),
                    );
                    self.feed(o, arrival_us);
                }
            }
            BoardMessage::Imu(m) => {
                let im = ImuMsg {
                    utime: m.utime,
                    gyro: m.gyro,
                    accel: m.accel,
                    mag: m.mag,
                    tb_angles: m.angles_rpy,
                    temp: m.temp,
                };
                self.record(arrival_us, "MBOT_IMU", im.encode());
            }
            BoardMessage::Vel(_)
            | BoardMessage::MotorVel(_)
            | BoardMessage::MotorPwm(_)
            | BoardMessage::AnalogIn(_) => {
                self.record(arrival_us, msg.topic().channel(), f.payload.clone());
            }
            // Pi→Pico topics never come from the board.
            _ => self.shared.count(|c| c.board_bad_messages += 1),
        }
    }

    /// True when the gate passes `o`; a rejection is counted in the link counters.
    fn gated(&mut self, o: &Odometry, arrival_us: i64) -> bool {
        let resyncs = self.gate.counts().resyncs;
        let verdict = self.gate.check(o, Some(arrival_us as f64 * 1e-6));
        let resynced = self.gate.counts().resyncs > resyncs;
        self.shared.count(|c| {
            if let Err(why) = verdict {
                c.odometry_rejected += 1;
                *c.odometry_rejected_by.entry(why.name().into()).or_default() += 1;
            }
            if resynced {
                c.odometry_resyncs += 1;
            }
        });
        verdict.is_ok()
    }

    fn feed(&self, o: Odometry, arrival_us: i64) {
        self.shared.safety.odometry_seen(arrival_us);
        self.shared.count(|c| c.odometry += 1);
        let _ = self.events.send(HwEvent::Odometry(o));
    }
}

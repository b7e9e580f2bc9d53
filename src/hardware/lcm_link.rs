//! `botlab robot --over-lcm`: botlab as a node beside the stock serial server and lidar
//! driver. Its inputs come from LCM instead of the serial ports (LIDAR, and
//! MBOT_ODOMETRY in the 2024 profile or ODOMETRY in 2021), and the command goes out as
//! MBOT_VEL_CMD (`twist2D_t`, 2024) or MBOT_MOTOR_COMMAND (2021) every 50 ms, as the
//! stock motion controller streams it; the watchdog holds the robot still (zero
//! commands) when either stream stops, exactly as on the serial path.
//!
//! 2024 lidar thetas are counter-clockwise in (0, 2π] and ascending, while the A1 turns
//! clockwise: the last beam of the list was measured first. Each beam is given its
//! share of the time since the previous scan, in measurement order, for de-skewing.

use std::time::{Duration, Instant};

use super::ports::{Device, HwEvent, LinkContext};
use super::recorder::LogItem;
use super::safety::{Hold, Watchdog, now_us};
use crate::geometry::wrap_angle;
use crate::lcm::codec::{LcmMessage, utime_to_seconds};
use crate::lcm::lidar::LidarMsg;
use crate::lcm::mbot2024::TwistMsg;
use crate::lcm::profile::LcmProfile;
use crate::lcm::types::{MotorCommandMsg, PoseMsg};
use crate::lcm::udpm::UdpmUrl;
use crate::lcm::udpm_receiver::UdpmReceiver;
use crate::lcm::udpm_sender::UdpmPublisher;
use crate::sensor::{Beam, Scan, VelocityCommand};

/// The command is sent this often (the stock controller's `handleTimeout(50)`).
const COMMAND_PERIOD: Duration = Duration::from_millis(50);
/// A scan's duration when the previous one's time is unknown or implausible, s.
const DEFAULT_SCAN_PERIOD_S: f64 = 0.1;

/// The odometry channel of `profile`.
pub fn odometry_channel(profile: LcmProfile) -> &'static str {
    match profile {
        LcmProfile::Y2024 => "MBOT_ODOMETRY",
        LcmProfile::Y2021 => "ODOMETRY",
    }
}

/// A LIDAR message as a scan: 2024 thetas counter-clockwise (the beam angle as is),
/// 2021 clockwise (negated, as the course code reads them); `period_s` the time the
/// turn took.
pub fn scan_of(msg: &LidarMsg, profile: LcmProfile, period_s: f64) -> Scan {
    match profile {
        LcmProfile::Y2021 => msg.to_scan(),
        LcmProfile::Y2024 => {
            let n = msg.rays.len();
            let step = period_s / n.max(1) as f64;
            let beams = msg
                .rays
                .iter()
                .enumerate()
                .map(|(i, r)| Beam {
                    range_m: r.range,
                    angle_rad: wrap_angle(f64::from(r.theta)) as f32,
                    dt_s: ((n - 1 - i) as f64 * step) as f32,
                })
                .collect();
            Scan {
                time_s: utime_to_seconds(msg.utime) - period_s,
                beams,
            }
        }
    }
}

/// The command message of `profile`.
fn command_message(
    profile: LcmProfile,
    cmd: VelocityCommand,
    t_us: i64,
) -> (&'static str, Vec<u8>) {
    match profile {
        LcmProfile::Y2024 => {
            let m = TwistMsg {
                utime: t_us,
                vx: cmd.linear_mps as f32,
                vy: 0.0,
                wz: cmd.angular_radps as f32,
            };
            ("MBOT_VEL_CMD", m.encode())
        }
        LcmProfile::Y2021 => {
            let m = MotorCommandMsg {
                utime: t_us,
                trans_v: cmd.linear_mps as f32,
                angular_v: cmd.angular_radps as f32,
            };
            ("MBOT_MOTOR_COMMAND", m.encode())
        }
    }
}

/// The LCM link's body: listens and commands until a stop is asked for, then sends
/// zero commands and returns.
pub fn run_lcm_link(ctx: LinkContext, url: UdpmUrl, profile: LcmProfile) {
    let fail = |why: String| {
        let _ = ctx
            .events
            .send(HwEvent::PortDown(Device::Board, why.clone()));
        let _ = ctx.events.send(HwEvent::PortDown(Device::Lidar, why));
    };
    let publisher = match UdpmPublisher::open(&url) {
        Ok(p) => p,
        Err(e) => return fail(format!("--over-lcm: cannot publish to {url}: {e}")),
    };
    let odometry = odometry_channel(profile);
    let receiver = match UdpmReceiver::open(&url, &["LIDAR", odometry], publisher.local_port()) {
        Ok(r) => r,
        Err(e) => return fail(format!("--over-lcm: cannot listen on {url}: {e}")),
    };
    let watchdog = Watchdog {
        timeout_us: (ctx.cfg.watchdog_timeout_s * 1e6) as i64,
    };
    let r = &ctx.cfg.robot;
    let clamp = |c: VelocityCommand| {
        let f = |v: f64, m: f64| if v.is_finite() { v.clamp(-m, m) } else { 0.0 };
        VelocityCommand {
            linear_mps: f(c.linear_mps, r.max_linear_mps),
            angular_radps: f(c.angular_radps, r.max_angular_radps),
        }
    };
    let record = |t_us: i64, channel: &'static str, data: Vec<u8>| {
        let _ = ctx.log.send(LogItem {
            timestamp_us: t_us,
            channel,
            data,
        });
    };
    let (mut heard_odometry, mut heard_lidar) = (false, false);
    let mut last_scan_utime: Option<i64> = None;
    let mut last_sent = Instant::now() - COMMAND_PERIOD;
    let mut holding: Option<Hold> = None;
    while !ctx.shared.safety.stopping() {
        while let Some(m) = receiver.try_recv() {
            let t_us = now_us();
            if m.channel == "LIDAR" {
                let Ok(msg) = LidarMsg::decode(&m.payload) else {
                    ctx.shared.count(|c| c.lidar_bad_samples += 1);
                    continue;
                };
                let period_s = last_scan_utime
                    .map(|u| (msg.utime - u) as f64 * 1e-6)
                    .filter(|p| (0.02..=0.5).contains(p))
                    .unwrap_or(DEFAULT_SCAN_PERIOD_S);
                last_scan_utime = Some(msg.utime);
                let scan = scan_of(&msg, profile, period_s);
                if !heard_lidar {
                    heard_lidar = true;
                    ctx.shared.safety.set_lidar_up(true);
                    let _ = ctx.events.send(HwEvent::PortUp(Device::Lidar));
                }
                ctx.shared.safety.scan_seen(t_us);
                ctx.shared.count(|c| c.scans += 1);
                record(t_us, "LIDAR", LidarMsg::from_scan(&scan).encode());
                let _ = ctx.events.send(HwEvent::Scan(scan));
            } else {
                let Ok(p) = PoseMsg::decode(&m.payload) else {
                    ctx.shared.count(|c| c.board_bad_messages += 1);
                    continue;
                };
                if !heard_odometry {
                    heard_odometry = true;
                    let _ = ctx.events.send(HwEvent::PortUp(Device::Board));
                }
                ctx.shared.safety.odometry_seen(t_us);
                ctx.shared.count(|c| c.odometry += 1);
                record(t_us, "ODOMETRY", p.encode());
                let _ = ctx.events.send(HwEvent::Odometry(p.to_odometry()));
            }
        }
        if last_sent.elapsed() >= COMMAND_PERIOD {
            let t_us = now_us();
            let hold = watchdog.check(t_us, &ctx.shared.safety.freshness());
            if hold.is_some() && holding.is_none() {
                ctx.shared.count(|c| c.holds += 1);
            }
            holding = hold;
            let cmd = match hold {
                Some(_) => VelocityCommand::default(),
                None => clamp(ctx.shared.safety.command()),
            };
            let (channel, payload) = command_message(profile, cmd, t_us);
            record(t_us, channel, payload.clone());
            publisher.publish(channel, payload);
            ctx.shared.count(|c| c.commands_sent += 1);
            last_sent = Instant::now();
        }
        std::thread::sleep(super::ports::POLL);
    }
    // Stopping: zeros, a few times (the board holds the last command it got).
    for _ in 0..3 {
        let (channel, payload) = command_message(profile, VelocityCommand::default(), now_us());
        publisher.publish(channel, payload);
        std::thread::sleep(Duration::from_millis(20));
    }
    drop(publisher);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lcm::lidar::LidarRay;

    #[test]
    fn a_2024_scan_keeps_its_counter_clockwise_angles_in_measurement_order() {
        let ray = |theta: f32| LidarRay {
            range: 1.0,
            theta,
            time: 0,
            intensity: 0.0,
        };
        let msg = LidarMsg {
            utime: 2_000_000,
            rays: vec![ray(0.5), ray(3.0), ray(std::f32::consts::TAU)],
        };
        let s = scan_of(&msg, LcmProfile::Y2024, 0.3);
        assert!((s.beams[0].angle_rad - 0.5).abs() < 1e-6);
        assert!((f64::from(s.beams[1].angle_rad) - wrap_angle(3.0)).abs() < 1e-6);
        assert!(s.beams[2].angle_rad.abs() < 1e-6);
        // The last in the list was measured first.
        assert!(s.beams[2].dt_s < s.beams[1].dt_s && s.beams[1].dt_s < s.beams[0].dt_s);
        assert!((s.time_s - 1.7).abs() < 1e-9);
        // 2021: clockwise, negated.
        let s21 = scan_of(&msg, LcmProfile::Y2021, 0.3);
        assert!((s21.beams[0].angle_rad + 0.5).abs() < 1e-6);
    }
}

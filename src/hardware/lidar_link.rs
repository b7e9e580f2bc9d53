//! The RPLidar's thread: opens the port (reopening with back-off), starts the motor
//! (DTR cleared) and a standard scan, assembles full turns into scans for the schedule,
//! records each turn, restarts the scan when the lidar falls silent, and on stop sends
//! STOP and stops the motor (DTR set).
//!
//! DTR on a pseudo-terminal fails (tests): that is counted, not fatal.

use std::time::{Duration, Instant};

use crossbeam_channel::Sender;
use serialport::SerialPort;

use super::config::HardwareConfig;
use super::lidar_turns::TurnAssembler;
use super::ports::{
    Backoff, Device, HwEvent, LinkContext, Shared, open_port, read_some, set_dtr,
    sleep_unless_stopped,
};
use super::recorder::LogItem;
use super::rplidar::Request;
use super::rplidar_stream::{LidarDecoder, LidarEvent};
use super::safety::now_us;
use crate::lcm::codec::LcmMessage;
use crate::lcm::lidar::LidarMsg;

/// The lidar thread's body (start it with `ports::spawn_link`).
pub fn run_lidar(ctx: LinkContext) {
    run(&ctx.cfg, &ctx.shared, &ctx.events, &ctx.log)
}

fn run(cfg: &HardwareConfig, shared: &Shared, events: &Sender<HwEvent>, log: &Sender<LogItem>) {
    let s = Duration::from_secs_f64;
    let mut backoff = Backoff::new(s(cfg.reopen_backoff_min_s), s(cfg.reopen_backoff_max_s));
    while !shared.safety.stopping() {
        match open_port(&cfg.lidar_port, cfg.lidar_baud) {
            Ok(port) => {
                shared.count(|c| c.lidar_opens += 1);
                shared.safety.set_lidar_up(true);
                let _ = events.send(HwEvent::PortUp(Device::Lidar));
                let opened = std::time::Instant::now();
                let why = serve(cfg, shared, events, log, port);
                shared.safety.set_lidar_up(false);
                let _ = events.send(HwEvent::PortDown(Device::Lidar, why));
                if !backoff.after_session(opened.elapsed(), &shared.safety) {
                    break;
                }
            }
            Err(e) => {
                shared.safety.set_lidar_up(false);
                let _ = events.send(HwEvent::PortDown(Device::Lidar, e.to_string()));
                if !sleep_unless_stopped(backoff.next_wait(), &shared.safety) {
                    break;
                }
            }
        }
    }
}

/// STOP, a short pause, input flushed, SCAN.
fn start_scan(port: &mut serialport::TTYPort) -> std::io::Result<()> {
    use std::io::Write;
    port.write_all(&Request::Stop.encode())?;
    std::thread::sleep(Duration::from_millis(2));
    let _ = port.clear(serialport::ClearBuffer::Input);
    port.write_all(&Request::Scan.encode())
}

fn serve(
    cfg: &HardwareConfig,
    shared: &Shared,
    events: &Sender<HwEvent>,
    log: &Sender<LogItem>,
    mut port: serialport::TTYPort,
) -> String {
    use std::io::Write;
    // Motor on: DTR cleared (the A1's MOTOCTL), then the SDK's 500 ms spin-up is left
    // to the turn assembler (turns that take too long are dropped).
    set_dtr(&mut port, false, shared);
    let mut decoder = LidarDecoder::new();
    let mut turns = TurnAssembler::new(
        cfg.lidar_mount_theta_rad,
        cfg.lidar_min_beams,
        cfg.lidar_max_turn_s,
    );
    let mut seen = decoder.stats;
    let mut dropped_seen = (0, 0);
    let mut buf = [0u8; 2048];
    let mut out = Vec::new();
    let restart_after = Duration::from_secs_f64(cfg.lidar_restart_after_s);
    if let Err(e) = start_scan(&mut port) {
        return format!("write failed: {e}");
    }
    let mut last_data = Instant::now();
    let why = loop {
        if shared.safety.stopping() {
            break "stopped".to_string();
        }
        if last_data.elapsed() > restart_after {
            shared.count(|c| c.lidar_restarts += 1);
            decoder.expect_descriptor();
            turns.reset();
            if let Err(e) = start_scan(&mut port) {
                break format!("write failed: {e}");
            }
            last_data = Instant::now();
        }
        let n = match read_some(&mut port, &mut buf) {
            Ok(0) => continue,
            Ok(n) => n,
            Err(e) => break format!("read failed: {e}"),
        };
        let arrival_us = now_us();
        decoder.push(&buf[..n], &mut out);
        for ev in out.drain(..) {
            let LidarEvent::Sample(sample) = ev else {
                continue;
            };
            last_data = Instant::now();
            if let Some(scan) = turns.push(sample, arrival_us as f64 * 1e-6) {
                // utime = the turn's start, `times` its beams', as replay reads them.
                let msg = LidarMsg::from_scan(&scan);
                let _ = log.send(LogItem {
                    timestamp_us: arrival_us,
                    channel: "LIDAR",
                    data: msg.encode(),
                });
                shared.safety.scan_seen(arrival_us);
                shared.count(|c| c.scans += 1);
                let _ = events.send(HwEvent::Scan(scan));
            }
        }
        let st = decoder.stats;
        let dropped = (turns.dropped_turns, turns.implausible_samples);
        shared.count(|c| {
            c.lidar_samples += st.samples - seen.samples;
            c.lidar_bad_samples += st.bad_samples - seen.bad_samples;
            c.dropped_turns += dropped.0 - dropped_seen.0;
            c.lidar_implausible_samples += dropped.1 - dropped_seen.1;
        });
        seen = st;
        dropped_seen = dropped;
    };
    // Stop scanning and the motor (best effort: the port may be gone).
    let _ = port.write_all(&Request::Stop.encode());
    let _ = port.flush();
    set_dtr(&mut port, true, shared);
    why
}

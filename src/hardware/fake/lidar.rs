//! A fake RPLIDAR A1 on a pseudo-terminal: answers STOP, SCAN/FORCE_SCAN, GET_INFO and
//! GET_HEALTH; while scanning it streams standard 5-byte samples as they are measured,
//! beam `i` of `n` at `turn start + i·period/n`, clockwise angle `360°·i/n`, measured
//! with the simulator's `measure_beam` at the world's true pose of that instant (the
//! simulator's own lidar model, so its convention is the simulator's).
//!
//! A pseudo-terminal has no DTR, so the motor is taken to spin whenever a scan was
//! asked for. Test controls: unplugging (a new pseudo-terminal after a while), silence (the motor stalls: nothing is sent, requests are
//! remembered and answered when it ends) and corruption of a fraction of the samples
//! (one random byte XORed).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use super::pty::{PlugEvent, Socket};
use super::world::WorldHandle;
use crate::hardware::rplidar::{Descriptor, Request, Sample, TYPE_HEALTH, TYPE_INFO};
use crate::sim::lidar_sim::{LidarConfig, measure_beam};

/// What the fake lidar saw and did.
#[derive(Clone, Debug, Default)]
pub struct LidarLog {
    /// SCAN / FORCE_SCAN requests.
    pub scan_requests: u64,
    /// STOP requests.
    pub stop_requests: u64,
    /// Samples sent.
    pub samples: u64,
    /// Samples corrupted on purpose.
    pub corrupted: u64,
    /// Full turns sent (start flags).
    pub turns: u64,
    /// Unix time (s) of the last sample sent before each silence, and of the first after.
    pub silences: Vec<(f64, f64)>,
    /// Unix times (s) the port was unplugged and plugged in again.
    pub unplugs: Vec<(f64, f64)>,
}

/// Test controls and the log.
#[derive(Debug, Default)]
pub struct LidarControl {
    stop: AtomicBool,
    /// True: the lidar sends nothing.
    pub silent: AtomicBool,
    unplug_for: Mutex<Option<Duration>>,
    /// Fraction of samples to corrupt.
    pub corrupt_fraction: Mutex<f64>,
    /// What happened.
    pub log: Mutex<LidarLog>,
}

impl LidarControl {
    /// Unplugs the port for `d`, then plugs it in again (a new pseudo-terminal, a
    /// lidar that is not scanning).
    pub fn unplug_for(&self, d: Duration) {
        *self.unplug_for.lock().unwrap_or_else(|e| e.into_inner()) = Some(d);
    }

    /// A copy of the log.
    pub fn log(&self) -> LidarLog {
        self.log.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }
}

/// The running fake lidar.
pub struct FakeLidar {
    /// Controls and log.
    pub control: Arc<LidarControl>,
    handle: Option<JoinHandle<()>>,
}

impl FakeLidar {
    /// Plugs a lidar in at `link`, measuring `world` with `cfg` (turns of
    /// `beams_per_turn` samples every `scan_period_s`).
    pub fn start(
        link: std::path::PathBuf,
        cfg: LidarConfig,
        world: WorldHandle,
        seed: u64,
    ) -> std::io::Result<Self> {
        let control = Arc::new(LidarControl::default());
        let socket = Socket::plug(link)?;
        let c = control.clone();
        let handle = std::thread::Builder::new()
            .name("fake-lidar".into())
            .spawn(move || run(socket, cfg, &world, seed, &c))?;
        Ok(Self {
            control,
            handle: Some(handle),
        })
    }
}

impl Drop for FakeLidar {
    fn drop(&mut self) {
        self.control.stop.store(true, Ordering::Release);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

fn run(
    mut socket: Socket,
    cfg: LidarConfig,
    world: &WorldHandle,
    seed: u64,
    control: &LidarControl,
) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut requests: Vec<u8> = Vec::new();
    let mut buf = [0u8; 256];
    let n = cfg.beams_per_turn;
    let beam_dt = cfg.scan_period_s / n as f64;
    // Scanning: the time of beam 0 and the next beam index (counting over turns).
    let mut scan: Option<(f64, u64)> = None;
    let mut pending: Vec<u8> = Vec::new();
    let mut last_sent = 0.0;
    let mut was_silent = false;
    let with_log = |f: &mut dyn FnMut(&mut LidarLog)| {
        f(&mut control.log.lock().unwrap_or_else(|e| e.into_inner()))
    };
    while !control.stop.load(Ordering::Acquire) {
        match socket.service(&control.unplug_for) {
            Some(PlugEvent::Unplugged) => {
                // Powered off with the port: not scanning when it comes back.
                (scan, requests, pending) = (None, Vec::new(), Vec::new());
            }
            Some(PlugEvent::Plugged {
                unplugged_at_s,
                plugged_at_s,
            }) => with_log(&mut |l| l.unplugs.push((unplugged_at_s, plugged_at_s))),
            None => {}
        }
        let Some(port) = socket.device() else {
            std::thread::sleep(Duration::from_millis(2));
            continue;
        };
        let got = port.read_some(&mut buf);
        requests.extend_from_slice(&buf[..got]);
        // Handle whole requests; skip bytes that start none.
        while !requests.is_empty() {
            match Request::decode(&requests) {
                Some((req, len)) => {
                    requests.drain(..len);
                    match req {
                        Request::Scan | Request::ForceScan => {
                            with_log(&mut |l| l.scan_requests += 1);
                            pending.extend(Descriptor::SCAN.encode());
                            let (_, now) = world.pose_at(f64::INFINITY);
                            scan = Some((now, 0));
                        }
                        Request::Stop | Request::Reset => {
                            with_log(&mut |l| l.stop_requests += 1);
                            scan = None;
                        }
                        Request::GetHealth => {
                            pending.extend(
                                Descriptor {
                                    len: 3,
                                    continuous: false,
                                    data_type: TYPE_HEALTH,
                                }
                                .encode(),
                            );
                            pending.extend([0, 0, 0]);
                        }
                        Request::GetInfo => {
                            pending.extend(
                                Descriptor {
                                    len: 20,
                                    continuous: false,
                                    data_type: TYPE_INFO,
                                }
                                .encode(),
                            );
                            pending.extend([0x18, 29, 1, 7]);
                            pending.extend([0xAB; 16]);
                        }
                        _ => {}
                    }
                }
                None if requests.len() >= 2 && requests[0] != 0xA5 => {
                    requests.remove(0);
                }
                None if requests.len() > 16 => {
                    requests.remove(0);
                }
                None => break,
            }
        }
        let silent = control.silent.load(Ordering::Acquire);
        if let Some((t0, next)) = &mut scan {
            let (_, latest) = world.pose_at(f64::INFINITY);
            while *t0 + *next as f64 * beam_dt <= latest {
                let t = *t0 + *next as f64 * beam_dt;
                let i = (*next % n as u64) as usize;
                *next += 1;
                if silent {
                    continue; // the beam is never sent
                }
                let (pose, _) = world.pose_at(t);
                let beam = measure_beam(&world.walls, &cfg, i, &pose, &mut rng);
                let s = Sample {
                    start: i == 0,
                    quality: if beam.range_m > 0.0 { 47 } else { 0 },
                    angle_q6: (i as f64 * 360.0 / n as f64 * 64.0).round() as u16,
                    distance_q2: (f64::from(beam.range_m) * 4000.0).round().min(65535.0) as u16,
                };
                let mut bytes = s.encode();
                let frac = *control
                    .corrupt_fraction
                    .lock()
                    .unwrap_or_else(|e| e.into_inner());
                if frac > 0.0 && rng.random::<f64>() < frac {
                    let k = rng.random_range(0..bytes.len());
                    bytes[k] ^= rng.random_range(1..=255u8);
                    with_log(&mut |l| l.corrupted += 1);
                }
                pending.extend(bytes);
                with_log(&mut |l| {
                    l.samples += 1;
                    l.turns += u64::from(i == 0);
                });
                if was_silent {
                    with_log(&mut |l| l.silences.push((last_sent, t)));
                    was_silent = false;
                }
                last_sent = t;
            }
        }
        if silent {
            was_silent = true;
        } else if !pending.is_empty() {
            port.write(&pending);
            pending.clear();
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

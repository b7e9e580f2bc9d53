//! A fake stock 2024 robot on LCM, for `botlab robot --over-lcm`: the world's physics
//! under the last MBOT_VEL_CMD received (the board holds a command until the next), the
//! serial server's MBOT_ODOMETRY at 25 Hz and the lidar driver's LIDAR at 10 Hz
//! (thetas counter-clockwise, ascending in (0, 2π], wall-clock utimes). The lidar can
//! be silenced for a while, as a driver that died.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::RigConfig;
use super::world::FakeWorld;
use crate::hardware::safety::now_us;
use crate::lcm::codec::LcmMessage;
use crate::lcm::lidar::{LidarMsg, LidarRay};
use crate::lcm::mbot2024::TwistMsg;
use crate::lcm::types::PoseMsg;
use crate::lcm::udpm::UdpmUrl;
use crate::lcm::udpm_receiver::UdpmReceiver;
use crate::lcm::udpm_sender::UdpmPublisher;
use crate::sensor::VelocityCommand;

/// The beams of one fake turn.
const BEAMS: usize = 300;

/// What the fake robot heard: each MBOT_VEL_CMD, as (Unix s, vx, wz).
#[derive(Clone, Debug, Default)]
pub struct StockLog {
    /// The commands.
    pub commands: Vec<(f64, f32, f32)>,
}

/// The fake robot; stops when dropped.
pub struct FakeStockRobot {
    /// The world.
    pub world: FakeWorld,
    log: Arc<Mutex<StockLog>>,
    lidar_quiet_until: Arc<Mutex<Option<Instant>>>,
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<()>>,
}

impl FakeStockRobot {
    /// Starts the world of `cfg` and the robot's LCM streams on `url`.
    pub fn start(cfg: &RigConfig, url: &UdpmUrl) -> Result<Self, String> {
        let world = cfg.start_world()?;
        let publisher = UdpmPublisher::open(url).map_err(|e| e.to_string())?;
        let receiver = UdpmReceiver::open(url, &["MBOT_VEL_CMD"], publisher.local_port())
            .map_err(|e| e.to_string())?;
        let log = Arc::new(Mutex::new(StockLog::default()));
        let quiet = Arc::new(Mutex::new(None::<Instant>));
        let stop = Arc::new(AtomicBool::new(false));
        let (w, l, q, s) = (world.handle(), log.clone(), quiet.clone(), stop.clone());
        let max_range = cfg.lidar.max_range_m;
        let handle = std::thread::Builder::new()
            .name("fake-stock-robot".into())
            .spawn(move || {
                let (mut next_odometry, mut next_scan) = (Instant::now(), Instant::now());
                while !s.load(Ordering::Acquire) {
                    while let Some(m) = receiver.try_recv() {
                        if let Ok(t) = TwistMsg::decode(&m.payload) {
                            w.lock().command = VelocityCommand {
                                linear_mps: t.vx.into(),
                                angular_radps: t.wz.into(),
                            };
                            let at = now_us() as f64 * 1e-6;
                            l.lock()
                                .unwrap_or_else(|e| e.into_inner())
                                .commands
                                .push((at, t.vx, t.wz));
                        }
                    }
                    let now = Instant::now();
                    if now >= next_odometry {
                        next_odometry += Duration::from_millis(40);
                        let pose = w.lock().odometry();
                        let m = PoseMsg {
                            utime: now_us(),
                            x: pose.x as f32,
                            y: pose.y as f32,
                            theta: pose.theta as f32,
                        };
                        publisher.publish("MBOT_ODOMETRY", m.encode());
                    }
                    let quiet = q
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .is_some_and(|until| now < until);
                    if now >= next_scan {
                        next_scan += Duration::from_millis(100);
                        if !quiet {
                            let utime = now_us();
                            let (pose, _) = w.pose_at(utime as f64 * 1e-6);
                            let rays = (1..=BEAMS)
                                .map(|k| {
                                    let theta = std::f64::consts::TAU * k as f64 / BEAMS as f64;
                                    let d =
                                        w.walls.ray(pose.x, pose.y, pose.theta + theta, max_range);
                                    LidarRay {
                                        range: if d < max_range { d as f32 } else { 0.0 },
                                        theta: theta as f32,
                                        time: utime,
                                        intensity: 47.0,
                                    }
                                })
                                .collect();
                            publisher.publish("LIDAR", LidarMsg { utime, rays }.encode());
                        }
                    }
                    std::thread::sleep(Duration::from_millis(5));
                }
            })
            .map_err(|e| e.to_string())?;
        Ok(Self {
            world,
            log,
            lidar_quiet_until: quiet,
            stop,
            handle: Some(handle),
        })
    }

    /// Silences the lidar driver for `d`.
    pub fn silence_lidar_for(&self, d: Duration) {
        *self
            .lidar_quiet_until
            .lock()
            .unwrap_or_else(|e| e.into_inner()) = Some(Instant::now() + d);
    }

    /// What the robot heard so far.
    pub fn log(&self) -> StockLog {
        self.log.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }
}

impl Drop for FakeStockRobot {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

//! A fake device's end of a pseudo-terminal pair, reachable at a fixed path through a
//! symlink, as udev's `/dev/mbot_lcm` and `/dev/rplidar` are. Unplugging removes the
//! symlink and closes both ends (the robot's reads fail); plugging in again makes a new
//! pair (a new `/dev/pts/N`) and points the symlink at it.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use serialport::{SerialPort, TTYPort};

/// The device side of a plugged-in pseudo-terminal.
pub struct PtyDevice {
    master: TTYPort,
    /// Held open so that the master does not read EIO while the robot has not
    /// opened its end yet.
    _slave: TTYPort,
}

impl PtyDevice {
    /// A new pair, its slave reachable at `link`.
    pub fn plug(link: &Path) -> std::io::Result<Self> {
        let (mut master, slave) = TTYPort::pair().map_err(std::io::Error::other)?;
        master
            .set_timeout(Duration::from_millis(2))
            .map_err(std::io::Error::other)?;
        let target = slave
            .name()
            .ok_or_else(|| std::io::Error::other("pseudo-terminal without a name"))?;
        // Replace the link atomically: a temporary link renamed over it.
        let tmp = link.with_extension("tmp-link");
        let _ = std::fs::remove_file(&tmp);
        std::os::unix::fs::symlink(&target, &tmp)?;
        std::fs::rename(&tmp, link)?;
        Ok(Self {
            master,
            _slave: slave,
        })
    }

    /// Removes the link (the device is gone); dropping `self` closes the pair.
    pub fn unplug(self, link: &Path) {
        let _ = std::fs::remove_file(link);
    }

    /// What the robot wrote (empty after a short wait).
    pub fn read_some(&mut self, buf: &mut [u8]) -> usize {
        self.master.read(buf).unwrap_or(0)
    }

    /// Writes to the robot; a full buffer (nobody reading) drops the bytes, as a
    /// device's USB FIFO would.
    pub fn write(&mut self, bytes: &[u8]) {
        let _ = self.master.write_all(bytes);
    }
}

/// What [`Socket::service`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PlugEvent {
    /// The device was unplugged.
    Unplugged,
    /// It was plugged in again (Unix times, s).
    Plugged {
        /// When it was unplugged.
        unplugged_at_s: f64,
        /// When it came back.
        plugged_at_s: f64,
    },
}

/// A device's port at a fixed link, which a test can unplug for a while.
pub struct Socket {
    link: PathBuf,
    device: Option<PtyDevice>,
    /// When to plug in again, and when it was unplugged (Unix s).
    replug: Option<(Instant, f64)>,
}

fn unix_s() -> f64 {
    crate::hardware::safety::now_us() as f64 * 1e-6
}

impl Socket {
    /// A device plugged in at `link`.
    pub fn plug(link: PathBuf) -> std::io::Result<Self> {
        Ok(Self {
            device: Some(PtyDevice::plug(&link)?),
            link,
            replug: None,
        })
    }

    /// Unplugs for the duration in `request` (taking it), plugs in again when due.
    pub fn service(&mut self, request: &Mutex<Option<Duration>>) -> Option<PlugEvent> {
        let asked = request.lock().unwrap_or_else(|e| e.into_inner()).take();
        if let Some(d) = asked
            && let Some(dev) = self.device.take()
        {
            dev.unplug(&self.link);
            self.replug = Some((Instant::now() + d, unix_s()));
            return Some(PlugEvent::Unplugged);
        }
        let (at, since) = self.replug?;
        if Instant::now() < at {
            return None;
        }
        self.replug = None;
        self.device = Some(PtyDevice::plug(&self.link).ok()?);
        Some(PlugEvent::Plugged {
            unplugged_at_s: since,
            plugged_at_s: unix_s(),
        })
    }

    /// The device, while plugged in.
    pub fn device(&mut self) -> Option<&mut PtyDevice> {
        self.device.as_mut()
    }
}

impl Drop for Socket {
    fn drop(&mut self) {
        if let Some(d) = self.device.take() {
            d.unplug(&self.link);
        }
    }
}

/// A scratch directory for the links of one test rig.
pub fn link_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("botlab-fake-{name}-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    dir
}

//! The bridge's channels: the latest message of each (one kept, as the stock bridge's
//! queue of one), in the order channels were first seen, with the old-data rule
//! (section 5.5) and the CHANNELS listing (channels heard from within 10 s).
//!
//! The tick only ever puts messages here (a short lock, an `Arc`); the connections'
//! threads read them and build their JSON themselves.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

use super::wire::errors;

/// Wall-clock µs since the Unix epoch: the 2024 software's utime (section 2.3).
pub fn wall_clock_us() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as i64)
}

/// A channel is listed in CHANNELS for this long after its last message.
pub const LISTED_FOR: Duration = Duration::from_secs(10);
/// A request's message older than this (by its utime) is dropped: the stock
/// service's `--discard-msgs 5`, µs.
pub const OLD_AFTER_US: i64 = 5_000_000;

/// A channel's latest message.
#[derive(Clone, Debug, PartialEq)]
pub struct Latest {
    /// Its type (`pose2D_t`, ...).
    pub dtype: &'static str,
    /// Its LCM payload, fingerprint first.
    pub bytes: Arc<Vec<u8>>,
    /// Its utime, wall-clock µs.
    pub utime: i64,
    /// Its number on the channel (1 for the first).
    pub seq: u64,
}

#[derive(Debug)]
struct Entry {
    name: String,
    dtype: &'static str,
    latest: Option<Latest>,
    received: Instant,
    seq: u64,
}

/// Every channel's latest message.
#[derive(Debug, Default)]
pub struct Channels {
    entries: Mutex<Vec<Entry>>,
}

impl Channels {
    fn with<R>(&self, f: impl FnOnce(&mut Vec<Entry>) -> R) -> R {
        let mut g = self.entries.lock().unwrap_or_else(|p| p.into_inner());
        f(&mut g)
    }

    /// Keeps `bytes` (a `dtype` message stamped `utime`) as `channel`'s latest.
    pub fn put(&self, channel: &str, dtype: &'static str, bytes: Vec<u8>, utime: i64) {
        let bytes = Arc::new(bytes);
        self.with(|entries| {
            let i = match entries.iter().position(|e| e.name == channel) {
                Some(i) => i,
                None => {
                    entries.push(Entry {
                        name: channel.to_string(),
                        dtype,
                        latest: None,
                        received: Instant::now(),
                        seq: 0,
                    });
                    entries.len() - 1
                }
            };
            let e = &mut entries[i];
            e.seq += 1;
            e.dtype = dtype;
            e.received = Instant::now();
            e.latest = Some(Latest {
                dtype,
                bytes,
                utime,
                seq: e.seq,
            });
        });
    }

    /// True once `channel` has had a message.
    pub fn known(&self, channel: &str) -> bool {
        self.with(|entries| entries.iter().any(|e| e.name == channel))
    }

    /// The reply to a request on `channel` at wall-clock `now_us`: its latest message,
    /// or the stock error (never seen; nothing since it was dropped; old, and dropped).
    pub fn request(&self, channel: &str, now_us: i64) -> Result<Latest, String> {
        self.with(|entries| {
            let Some(e) = entries.iter_mut().find(|e| e.name == channel) else {
                return Err(errors::no_channel(channel));
            };
            let Some(latest) = &e.latest else {
                return Err(errors::no_data(channel));
            };
            if now_us.saturating_sub(latest.utime) > OLD_AFTER_US {
                e.latest = None;
                return Err(errors::old(channel));
            }
            Ok(latest.clone())
        })
    }

    /// `channel`'s latest message if it is newer than number `seen`.
    pub fn newer(&self, channel: &str, seen: u64) -> Option<Latest> {
        self.with(|entries| {
            let e = entries.iter().find(|e| e.name == channel)?;
            (e.seq > seen).then(|| e.latest.clone()).flatten()
        })
    }

    /// The number of `channel`'s latest message (0: none yet).
    pub fn seq(&self, channel: &str) -> u64 {
        self.with(|entries| {
            entries
                .iter()
                .find(|e| e.name == channel)
                .map_or(0, |e| e.seq)
        })
    }

    /// CHANNELS' `data`: the channels heard from within [`LISTED_FOR`].
    pub fn listing(&self) -> Value {
        self.with(|entries| {
            Value::Array(
                entries
                    .iter()
                    .filter(|e| e.received.elapsed() <= LISTED_FOR)
                    .map(|e| json!({"channel": e.name, "dtype": e.dtype, "queue_size": 1}))
                    .collect(),
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_follow_the_stock_rules() {
        let c = Channels::default();
        assert_eq!(
            c.request("SLAM_POSE", 0).unwrap_err(),
            "Bad MBot request. No channel: SLAM_POSE"
        );
        c.put("SLAM_POSE", "pose2D_t", vec![1, 2], 10_000_000);
        c.put("LIDAR", "lidar_t", vec![3], 10_000_000);
        let l = c.request("SLAM_POSE", 12_000_000).unwrap();
        assert_eq!(
            (l.dtype, l.seq, l.bytes.as_slice()),
            ("pose2D_t", 1, &[1u8, 2][..])
        );
        // Future utimes pass; older than 5 s is dropped, then there is no data.
        assert!(c.request("SLAM_POSE", 0).is_ok());
        assert_eq!(
            c.request("SLAM_POSE", 15_000_001).unwrap_err(),
            "Data on channel SLAM_POSE is old."
        );
        assert_eq!(
            c.request("SLAM_POSE", 15_000_001).unwrap_err(),
            "No data on channel: SLAM_POSE"
        );
        c.put("SLAM_POSE", "pose2D_t", vec![4], 15_000_000);
        assert_eq!(c.request("SLAM_POSE", 15_000_001).unwrap().seq, 2);
        assert_eq!(c.newer("SLAM_POSE", 1).map(|l| l.seq), Some(2));
        assert_eq!(c.newer("SLAM_POSE", 2), None);
        let names: Vec<String> = c
            .listing()
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["channel"].as_str().unwrap().to_string())
            .collect();
        assert_eq!(names, ["SLAM_POSE", "LIDAR"]);
        assert_eq!(c.listing()[1]["dtype"], "lidar_t");
        assert_eq!(c.listing()[1]["queue_size"], 1);
    }
}

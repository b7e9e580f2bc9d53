//! The RPLidar's byte stream decoded: response descriptors, single responses, and
//! standard scan samples with the SDK's resynchronisation (a position whose check bits
//! fail costs one byte and the decoder slides on; see `rplidar`).

use super::rplidar::{Descriptor, Sample, TYPE_SCAN_SAMPLE};

/// What the lidar stream contained.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LidarEvent {
    /// A response descriptor.
    Descriptor(Descriptor),
    /// The data of a single response (info, health, …).
    Response {
        /// Its data type.
        data_type: u8,
        /// Its bytes.
        data: Vec<u8>,
    },
    /// A scan sample.
    Sample(Sample),
}

/// Counters of the lidar decoder, cumulative.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LidarStats {
    /// Samples delivered.
    pub samples: u64,
    /// Positions where a sample failed its checks (each costs one skipped byte).
    pub bad_samples: u64,
    /// Bytes discarded (outside a response, or while resynchronising).
    pub skipped_bytes: u64,
    /// Descriptors seen.
    pub descriptors: u64,
}

/// What the decoder expects next.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
enum Expect {
    /// A descriptor (nothing asked yet, or after a single response).
    #[default]
    Descriptor,
    /// `n` bytes of a single response of this type.
    Single(u8, usize),
    /// Scan samples, until the next descriptor is asked for.
    Samples,
}

/// Decodes the lidar's byte stream, fed in arbitrary pieces. Never panics.
#[derive(Clone, Debug, Default)]
pub struct LidarDecoder {
    buf: Vec<u8>,
    expect: Expect,
    /// Counters since creation.
    pub stats: LidarStats,
}

impl LidarDecoder {
    /// A decoder waiting for a descriptor.
    pub fn new() -> Self {
        Self::default()
    }

    /// Forgets the buffered bytes and waits for a descriptor (after a new request).
    pub fn expect_descriptor(&mut self) {
        self.buf.clear();
        self.expect = Expect::Descriptor;
    }

    /// Feeds `bytes`, appending every complete event to `out`.
    pub fn push(&mut self, bytes: &[u8], out: &mut Vec<LidarEvent>) {
        self.buf.extend_from_slice(bytes);
        let mut at = 0;
        loop {
            let rest = &self.buf[at..];
            match self.expect {
                Expect::Descriptor => {
                    if rest.len() < 7 {
                        break;
                    }
                    match Descriptor::decode(rest) {
                        Some(d) => {
                            at += 7;
                            self.stats.descriptors += 1;
                            self.expect = match (d.continuous, d.data_type, d.len) {
                                (true, TYPE_SCAN_SAMPLE, 5) => Expect::Samples,
                                (false, t, n) if n <= 4096 => Expect::Single(t, n as usize),
                                // Express and other modes are not decoded: skip.
                                _ => Expect::Descriptor,
                            };
                            out.push(LidarEvent::Descriptor(d));
                        }
                        None => {
                            at += 1;
                            self.stats.skipped_bytes += 1;
                        }
                    }
                }
                Expect::Single(data_type, n) => {
                    if rest.len() < n {
                        break;
                    }
                    out.push(LidarEvent::Response {
                        data_type,
                        data: rest[..n].to_vec(),
                    });
                    at += n;
                    self.expect = Expect::Descriptor;
                }
                Expect::Samples => {
                    if rest.len() < Sample::LEN {
                        break;
                    }
                    match Sample::decode(rest) {
                        Some(s) => {
                            at += Sample::LEN;
                            self.stats.samples += 1;
                            out.push(LidarEvent::Sample(s));
                        }
                        None => {
                            at += 1;
                            self.stats.bad_samples += 1;
                            self.stats.skipped_bytes += 1;
                        }
                    }
                }
            }
        }
        self.buf.drain(..at);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hardware::rplidar::TYPE_HEALTH;

    #[test]
    fn stream_of_responses_and_samples_with_resync() {
        let samples: Vec<Sample> = (0..4)
            .map(|i| Sample {
                start: i == 0,
                quality: 15,
                angle_q6: i * 640,
                distance_q2: 4000,
            })
            .collect();
        let mut stream = vec![0x00, 0xa5];
        stream.extend(
            Descriptor {
                len: 3,
                continuous: false,
                data_type: TYPE_HEALTH,
            }
            .encode(),
        );
        stream.extend([0, 0, 0]);
        stream.extend(Descriptor::SCAN.encode());
        stream.extend(samples[0].encode());
        stream.push(0x00); // a stray byte: C bit of the next position fails
        for s in &samples[1..] {
            stream.extend(s.encode());
        }
        let mut d = LidarDecoder::new();
        let mut out = Vec::new();
        for piece in stream.chunks(4) {
            d.push(piece, &mut out);
        }
        let got: Vec<Sample> = out
            .iter()
            .filter_map(|e| match e {
                LidarEvent::Sample(s) => Some(*s),
                _ => None,
            })
            .collect();
        assert_eq!(got, samples);
        assert!(out.contains(&LidarEvent::Response {
            data_type: TYPE_HEALTH,
            data: vec![0, 0, 0]
        }));
        assert_eq!(d.stats.descriptors, 2);
        assert!(d.stats.bad_samples >= 1);
    }
}

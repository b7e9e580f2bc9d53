//! The MBot control board's serial framing ("rosserial-like"), as pure functions over
//! bytes: [`encode_frame`] builds one packet, [`FrameDecoder`] finds packets in a byte
//! stream, counting and dropping the damaged ones.
//!
//! Spec: `../shared/docs/hardware-protocols.md` §1.2. A packet is
//! `FF FE len_lo len_hi len_ck topic_lo topic_hi payload… payload_ck` with
//! `len_ck = 255 − ((len_lo + len_hi) mod 256)` and
//! `payload_ck = 255 − ((topic_lo + topic_hi + Σ payload) mod 256)`. The firmware encodes
//! the low bytes as `value mod 255`, which equals little-endian for every value below
//! 255; the encoder here refuses 255 and above, so both agree byte for byte.
//!
//! Resynchronisation: there is no escaping (0xFF may occur inside payloads), so after a
//! bad header or checksum the decoder drops only the first byte of the candidate and
//! searches for the next 0xFF. A valid packet is thus lost only if a false candidate
//! that passes both checksums spans it.

/// First byte of every packet.
pub const SYNC: u8 = 0xFF;
/// Second byte: the "rosserial ROS2-compatible" protocol version flag.
pub const VERSION: u8 = 0xFE;
/// Bytes a packet adds around its payload.
pub const OVERHEAD: usize = 8;
/// Largest payload and topic id the encoder produces (the firmware's `mod 255` low
/// byte is wrong from 255 on). The largest real payload is 76 bytes (IMU).
pub const MAX_FIELD: usize = 254;

/// Checksum of the length bytes.
fn length_checksum(lo: u8, hi: u8) -> u8 {
    255 - lo.wrapping_add(hi)
}

/// Checksum of the topic bytes and the payload.
fn payload_checksum(topic_lo: u8, topic_hi: u8, payload: &[u8]) -> u8 {
    let sum = payload
        .iter()
        .fold(topic_lo.wrapping_add(topic_hi), |s, &b| s.wrapping_add(b));
    255 - sum
}

/// A packet that cannot be encoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    /// Payload longer than [`MAX_FIELD`].
    #[error("payload of {0} bytes: the board's framing encodes at most {MAX_FIELD}")]
    PayloadTooLong(usize),
    /// Topic id above [`MAX_FIELD`].
    #[error("topic id {0}: the board's framing encodes at most {MAX_FIELD}")]
    TopicTooLarge(u16),
}

/// One packet: sync, version, length and its checksum, topic, payload, checksum.
pub fn encode_frame(topic: u16, payload: &[u8]) -> Result<Vec<u8>, FrameError> {
    if payload.len() > MAX_FIELD {
        return Err(FrameError::PayloadTooLong(payload.len()));
    }
    if usize::from(topic) > MAX_FIELD {
        return Err(FrameError::TopicTooLarge(topic));
    }
    let [len_lo, len_hi] = (payload.len() as u16).to_le_bytes();
    let [topic_lo, topic_hi] = topic.to_le_bytes();
    let mut out = Vec::with_capacity(payload.len() + OVERHEAD);
    out.extend_from_slice(&[
        SYNC,
        VERSION,
        len_lo,
        len_hi,
        length_checksum(len_lo, len_hi),
        topic_lo,
        topic_hi,
    ]);
    out.extend_from_slice(payload);
    out.push(payload_checksum(topic_lo, topic_hi, payload));
    Ok(out)
}

/// A packet found in the stream.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Frame {
    /// Topic id.
    pub topic: u16,
    /// Payload bytes.
    pub payload: Vec<u8>,
}

/// What the decoder has seen, cumulative.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FrameStats {
    /// Whole packets delivered.
    pub frames: u64,
    /// Candidates dropped for a wrong version byte, length checksum or absurd length.
    pub bad_headers: u64,
    /// Candidates dropped for a wrong payload checksum.
    pub bad_checksums: u64,
    /// Bytes discarded while looking for a sync byte (including dropped candidates'
    /// first bytes).
    pub skipped_bytes: u64,
}

impl FrameStats {
    /// Candidates dropped, for any reason.
    pub fn dropped(&self) -> u64 {
        self.bad_headers + self.bad_checksums
    }
}

/// Finds packets in a byte stream fed in arbitrary pieces. Never panics; memory is
/// bounded by one packet plus the piece being fed.
#[derive(Clone, Debug, Default)]
pub struct FrameDecoder {
    buf: Vec<u8>,
    /// Counters since creation.
    pub stats: FrameStats,
}

impl FrameDecoder {
    /// A decoder with nothing buffered.
    pub fn new() -> Self {
        Self::default()
    }

    /// Feeds `bytes` and appends every packet completed by them to `out`.
    pub fn push(&mut self, bytes: &[u8], out: &mut Vec<Frame>) {
        self.buf.extend_from_slice(bytes);
        let mut start = 0;
        loop {
            // Discard up to the next sync byte.
            match self.buf[start..].iter().position(|&b| b == SYNC) {
                Some(i) => {
                    self.stats.skipped_bytes += i as u64;
                    start += i;
                }
                None => {
                    self.stats.skipped_bytes += (self.buf.len() - start) as u64;
                    start = self.buf.len();
                    break;
                }
            }
            let rest = &self.buf[start..];
            if rest.len() < OVERHEAD - 1 {
                break;
            }
            let len = usize::from(u16::from_le_bytes([rest[2], rest[3]]));
            let header_ok = rest[1] == VERSION
                && rest[4] == length_checksum(rest[2], rest[3])
                && len <= MAX_FIELD;
            if !header_ok {
                self.stats.bad_headers += 1;
                self.stats.skipped_bytes += 1;
                start += 1;
                continue;
            }
            if rest.len() < len + OVERHEAD {
                break;
            }
            let payload = &rest[7..7 + len];
            if rest[7 + len] != payload_checksum(rest[5], rest[6], payload) {
                self.stats.bad_checksums += 1;
                self.stats.skipped_bytes += 1;
                start += 1;
                continue;
            }
            out.push(Frame {
                topic: u16::from_le_bytes([rest[5], rest[6]]),
                payload: payload.to_vec(),
            });
            self.stats.frames += 1;
            start += len + OVERHEAD;
        }
        self.buf.drain(..start);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decode_all(bytes: &[u8]) -> (Vec<Frame>, FrameStats) {
        let mut d = FrameDecoder::new();
        let mut out = Vec::new();
        d.push(bytes, &mut out);
        (out, d.stats)
    }

    #[test]
    fn timesync_vector_from_the_document() {
        let payload = 1_700_000_000_000_000i64.to_le_bytes();
        let frame = encode_frame(201, &payload).unwrap();
        assert_eq!(
            frame,
            [
                0xff, 0xfe, 0x08, 0x00, 0xf7, 0xc9, 0x00, 0x00, 0x40, 0x1e, 0x18, 0x24, 0x0a, 0x06,
                0x00, 0x8c
            ]
        );
        let (frames, stats) = decode_all(&frame);
        assert_eq!(
            frames,
            [Frame {
                topic: 201,
                payload: payload.to_vec()
            }]
        );
        assert_eq!(
            stats,
            FrameStats {
                frames: 1,
                ..Default::default()
            }
        );
    }

    #[test]
    fn encoder_refuses_what_the_firmware_would_garble() {
        assert_eq!(
            encode_frame(201, &[0; 255]),
            Err(FrameError::PayloadTooLong(255))
        );
        assert_eq!(encode_frame(255, &[]), Err(FrameError::TopicTooLarge(255)));
        assert!(encode_frame(254, &[0; 254]).is_ok());
    }

    #[test]
    fn split_feeding_and_damage_are_handled() {
        let a = encode_frame(210, &[1, 2, 3, 0xff, 0xfe]).unwrap();
        let b = encode_frame(234, &[9; 20]).unwrap();
        let mut bad = b.clone();
        bad[10] ^= 0x40; // payload byte: checksum fails
        let mut bad_len = a.clone();
        bad_len[4] ^= 1; // length checksum fails
        let stream: Vec<u8> = [&[0x00, 0xff][..], &a, &bad, &bad_len, &b, &a[..3]].concat();
        let mut d = FrameDecoder::new();
        let mut out = Vec::new();
        for piece in stream.chunks(3) {
            d.push(piece, &mut out);
        }
        let topics: Vec<u16> = out.iter().map(|f| f.topic).collect();
        assert_eq!(topics, [210, 234]);
        assert_eq!(out[0].payload, [1, 2, 3, 0xff, 0xfe]);
        assert_eq!(d.stats.bad_checksums, 1);
        // Bad headers: the lone 0xff before `a` (followed by 0xff, not 0xfe), the damaged
        // length, and the 0xff 0xfe inside the damaged packet's payload (its length
        // checksum fails).
        assert_eq!(d.stats.bad_headers, 3);
        // The partial packet at the end stays buffered, and completes later.
        d.push(&a[3..], &mut out);
        assert_eq!(out.len(), 3);
    }
}

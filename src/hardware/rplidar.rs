//! The Slamtec RPLIDAR A1 serial protocol, as pure functions over bytes: requests,
//! response descriptors, the 5-byte standard scan sample, and a stream decoder that
//! resynchronises as the SDK does.
//!
//! Spec: `../shared/docs/hardware-protocols.md` §3. Requests are `A5 cmd` or, with a
//! payload, `A5 cmd size payload… xor` (xor of every preceding byte). A response starts
//! with the descriptor `A5 5A len(30 bits)|mode(2 bits) type`. A standard scan sample is
//! `quality<<2 | ¬S<<1 | S`, `angle_q6<<1 | 1` (u16 LE), `distance_q2` (u16 LE); the
//! angle is **clockwise** seen from above, in degrees = angle_q6 / 64, the distance in
//! mm = distance_q2 / 4 (0: no return). Resync rule (SDK `handler_normalnode.cpp`): a
//! sample is accepted only if S ≠ ¬S and the check bit C is 1, otherwise the decoder
//! slides by one byte; here also the angle must be below 360°. The stream decoder is
//! `rplidar_stream`.

/// Request start byte.
pub const REQUEST_SYNC: u8 = 0xA5;
/// Second byte of a response descriptor.
pub const DESCRIPTOR_SYNC2: u8 = 0x5A;
/// Data type of the standard scan samples.
pub const TYPE_SCAN_SAMPLE: u8 = 0x81;
/// Data type of the GET_INFO response.
pub const TYPE_INFO: u8 = 0x04;
/// Data type of the GET_HEALTH response.
pub const TYPE_HEALTH: u8 = 0x06;

/// A request to the lidar.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Request {
    /// 0x25: stop scanning (wait ≥ 1 ms after).
    Stop,
    /// 0x40: reboot (wait ≥ 2 ms, flush input).
    Reset,
    /// 0x20: standard scan.
    Scan,
    /// 0x21: scan even if the rotation is unstable.
    ForceScan,
    /// 0x82: express scan (legacy: all zero).
    ExpressScan {
        /// Work mode.
        mode: u8,
        /// Work flags.
        flags: u16,
        /// Parameter.
        param: u16,
    },
    /// 0x50: device info.
    GetInfo,
    /// 0x52: health.
    GetHealth,
    /// 0x59: sample period.
    GetSampleRate,
    /// 0x84: configuration entry.
    GetLidarConf(u32),
    /// 0xF0: motor duty 0-1023 (A2/A3 accessory board; harmless on an A1).
    SetMotorPwm(u16),
    /// 0xFF: accessory board flags.
    GetAccBoardFlag,
}

impl Request {
    /// The bytes on the wire.
    pub fn encode(&self) -> Vec<u8> {
        let (cmd, payload): (u8, Vec<u8>) = match *self {
            Request::Stop => (0x25, vec![]),
            Request::Reset => (0x40, vec![]),
            Request::Scan => (0x20, vec![]),
            Request::ForceScan => (0x21, vec![]),
            Request::ExpressScan { mode, flags, param } => {
                let mut p = vec![mode];
                p.extend(flags.to_le_bytes());
                p.extend(param.to_le_bytes());
                (0x82, p)
            }
            Request::GetInfo => (0x50, vec![]),
            Request::GetHealth => (0x52, vec![]),
            Request::GetSampleRate => (0x59, vec![]),
            Request::GetLidarConf(t) => (0x84, t.to_le_bytes().to_vec()),
            Request::SetMotorPwm(p) => (0xF0, p.to_le_bytes().to_vec()),
            Request::GetAccBoardFlag => (0xFF, 0u32.to_le_bytes().to_vec()),
        };
        let mut out = vec![REQUEST_SYNC, cmd];
        if cmd & 0x80 != 0 {
            out.push(payload.len() as u8);
            out.extend(&payload);
            let xor = out.iter().fold(0, |x, b| x ^ b);
            out.push(xor);
        }
        out
    }

    /// The request starting `bytes`, and its length (for the fake lidar); `None` when
    /// incomplete or not a request this module knows.
    pub fn decode(bytes: &[u8]) -> Option<(Self, usize)> {
        if bytes.first() != Some(&REQUEST_SYNC) {
            return None;
        }
        let cmd = *bytes.get(1)?;
        let simple = match cmd {
            0x25 => Some(Request::Stop),
            0x40 => Some(Request::Reset),
            0x20 => Some(Request::Scan),
            0x21 => Some(Request::ForceScan),
            0x50 => Some(Request::GetInfo),
            0x52 => Some(Request::GetHealth),
            0x59 => Some(Request::GetSampleRate),
            _ => None,
        };
        if let Some(r) = simple {
            return Some((r, 2));
        }
        let size = usize::from(*bytes.get(2)?);
        let frame = bytes.get(..3 + size + 1)?;
        let xor = frame[..3 + size].iter().fold(0, |x, b| x ^ b);
        if xor != frame[3 + size] {
            return None;
        }
        let p = &frame[3..3 + size];
        let u16_at = |i: usize| p.get(i..i + 2).map(|b| u16::from_le_bytes([b[0], b[1]]));
        let req = match (cmd, size) {
            (0x82, 5) => Request::ExpressScan {
                mode: p[0],
                flags: u16_at(1)?,
                param: u16_at(3)?,
            },
            (0x84, 4) => Request::GetLidarConf(u32::from_le_bytes(p.try_into().ok()?)),
            (0xF0, 2) => Request::SetMotorPwm(u16_at(0)?),
            (0xFF, 4) => Request::GetAccBoardFlag,
            _ => return None,
        };
        Some((req, frame.len()))
    }
}

/// A response descriptor: how long each data packet is, single or continuous, and the
/// data type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Descriptor {
    /// Bytes of each data packet (30 bits).
    pub len: u32,
    /// True for a continuous (multiple-response) answer such as a scan.
    pub continuous: bool,
    /// Data type.
    pub data_type: u8,
}

impl Descriptor {
    /// The descriptor of the standard scan: `a5 5a 05 00 00 40 81`.
    pub const SCAN: Descriptor = Descriptor {
        len: 5,
        continuous: true,
        data_type: TYPE_SCAN_SAMPLE,
    };

    /// The 7 bytes on the wire.
    pub fn encode(&self) -> [u8; 7] {
        let word = (self.len & 0x3FFF_FFFF) | (u32::from(self.continuous) << 30);
        let [a, b, c, d] = word.to_le_bytes();
        [REQUEST_SYNC, DESCRIPTOR_SYNC2, a, b, c, d, self.data_type]
    }

    /// Parses 7 bytes, `None` if they are not a descriptor (or the send mode is
    /// neither 0 nor 1).
    pub fn decode(b: &[u8]) -> Option<Self> {
        let b = b.get(..7)?;
        if b[0] != REQUEST_SYNC || b[1] != DESCRIPTOR_SYNC2 {
            return None;
        }
        let word = u32::from_le_bytes([b[2], b[3], b[4], b[5]]);
        let mode = word >> 30;
        (mode <= 1).then_some(Self {
            len: word & 0x3FFF_FFFF,
            continuous: mode == 1,
            data_type: b[6],
        })
    }
}

/// One standard scan sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sample {
    /// First sample of a new turn.
    pub start: bool,
    /// Return strength, 0-63.
    pub quality: u8,
    /// Clockwise angle, degrees × 64 (below 23040).
    pub angle_q6: u16,
    /// Distance, mm × 4; 0 = no return.
    pub distance_q2: u16,
}

impl Sample {
    /// Bytes of a sample.
    pub const LEN: usize = 5;

    /// The 5 bytes on the wire (quality above 63 and angles of 512° and more are cut).
    pub fn encode(&self) -> [u8; 5] {
        let s = u8::from(self.start);
        let b0 = (self.quality.min(63) << 2) | ((1 - s) << 1) | s;
        let [a0, a1] = (((self.angle_q6 & 0x7FFF) << 1) | 1).to_le_bytes();
        let [d0, d1] = self.distance_q2.to_le_bytes();
        [b0, a0, a1, d0, d1]
    }

    /// Parses 5 bytes; `None` unless S ≠ ¬S, C = 1 and the angle is below 360°.
    pub fn decode(b: &[u8]) -> Option<Self> {
        let b = b.get(..Self::LEN)?;
        let start = b[0] & 1 == 1;
        let not_start = b[0] & 2 == 2;
        if start == not_start || b[1] & 1 == 0 {
            return None;
        }
        let angle_q6 = u16::from_le_bytes([b[1], b[2]]) >> 1;
        if angle_q6 >= 360 * 64 {
            return None;
        }
        Some(Self {
            start,
            quality: b[0] >> 2,
            angle_q6,
            distance_q2: u16::from_le_bytes([b[3], b[4]]),
        })
    }

    /// Clockwise angle, degrees.
    pub fn angle_deg(&self) -> f64 {
        f64::from(self.angle_q6) / 64.0
    }

    /// Range, metres (0 = no return).
    pub fn range_m(&self) -> f64 {
        f64::from(self.distance_q2) / 4000.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn request_vectors_from_the_document() {
        assert_eq!(Request::Scan.encode(), [0xa5, 0x20]);
        assert_eq!(Request::Stop.encode(), [0xa5, 0x25]);
        assert_eq!(
            Request::ExpressScan {
                mode: 0,
                flags: 0,
                param: 0
            }
            .encode(),
            [0xa5, 0x82, 0x05, 0, 0, 0, 0, 0, 0x22]
        );
        assert_eq!(
            Request::SetMotorPwm(660).encode(),
            [0xa5, 0xf0, 0x02, 0x94, 0x02, 0xc1]
        );
        let all = [
            Request::Stop,
            Request::Reset,
            Request::Scan,
            Request::ForceScan,
            Request::ExpressScan {
                mode: 1,
                flags: 2,
                param: 0x0304,
            },
            Request::GetInfo,
            Request::GetHealth,
            Request::GetSampleRate,
            Request::GetLidarConf(0x70),
            Request::SetMotorPwm(700),
            Request::GetAccBoardFlag,
        ];
        for r in all {
            let b = r.encode();
            assert_eq!(Request::decode(&b), Some((r, b.len())), "{r:?}");
        }
        assert_eq!(
            Request::decode(&[0xa5, 0xf0, 0x02, 0x94]),
            None,
            "incomplete"
        );
    }

    #[test]
    fn descriptor_vectors_from_the_document() {
        let cases: [([u8; 7], u32, bool, u8); 5] = [
            ([0xa5, 0x5a, 0x05, 0, 0, 0x40, 0x81], 5, true, 0x81),
            ([0xa5, 0x5a, 0x14, 0, 0, 0, 0x04], 20, false, 0x04),
            ([0xa5, 0x5a, 0x03, 0, 0, 0, 0x06], 3, false, 0x06),
            ([0xa5, 0x5a, 0x54, 0, 0, 0x40, 0x82], 84, true, 0x82),
            ([0xa5, 0x5a, 0x04, 0, 0, 0, 0x15], 4, false, 0x15),
        ];
        for (bytes, len, continuous, data_type) in cases {
            let d = Descriptor {
                len,
                continuous,
                data_type,
            };
            assert_eq!(Descriptor::decode(&bytes), Some(d));
            assert_eq!(d.encode(), bytes);
        }
        assert_eq!(Descriptor::SCAN.encode(), cases[0].0);
    }

    #[test]
    fn sample_vector_and_check_bits() {
        let s = Sample::decode(&[0xbd, 0x01, 0x2d, 0xa0, 0x0f]).unwrap();
        assert_eq!(
            (s.start, s.quality, s.angle_deg(), s.range_m()),
            (true, 47, 90.0, 1.0)
        );
        assert_eq!(s.encode(), [0xbd, 0x01, 0x2d, 0xa0, 0x0f]);
        let t = Sample {
            start: false,
            quality: 10,
            angle_q6: 23039,
            distance_q2: 65535,
        };
        assert_eq!(Sample::decode(&t.encode()), Some(t));
        assert_eq!(
            Sample::decode(&[0xbf, 0x01, 0x2d, 0xa0, 0x0f]),
            None,
            "S = ¬S"
        );
        assert_eq!(
            Sample::decode(&[0xbd, 0x00, 0x2d, 0xa0, 0x0f]),
            None,
            "C = 0"
        );
        assert_eq!(
            Sample::decode(&[0xbd, 0x01, 0xb4, 0, 0]),
            None,
            "360 degrees"
        );
    }
}

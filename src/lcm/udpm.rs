//! LCM's UDP multicast transport (`udpm://`), publishing side: the URL and the datagrams
//! of one message.
//!
//! Protocol (LCM's "UDP Multicast Protocol" and `lcm/lcm_udpm.c`, `lcm/udpm_util.h`):
//! every message gets the next sequence number (u32, wrapping). All integers are
//! big-endian.
//! * A message whose channel, its NUL and its payload fit [`SHORT_MESSAGE_MAX_SIZE`]
//!   goes in one datagram: magic `LC02` (0x4c433032), seqno, channel, NUL, payload.
//! * A larger one is cut into `ceil((channel + 1 + payload) / FRAGMENT_MAX_PAYLOAD)`
//!   fragments (at most 65535), each: magic `LC03` (0x4c433033), seqno, payload size
//!   (u32), fragment offset into the payload (u32), fragment number (u16), fragment
//!   count (u16); fragment 0 then carries the channel and its NUL and the first
//!   `FRAGMENT_MAX_PAYLOAD - (channel + 1)` payload bytes, the others up to
//!   `FRAGMENT_MAX_PAYLOAD` payload bytes each.
//!
//! The limits are LCM's on Linux: a datagram is then at most 65507 bytes, the largest
//! UDP payload over IPv4 (LCM on macOS uses 1435/1423; its receivers take either).
//! The sender is [`super::udpm_sender`].

use std::net::{Ipv4Addr, SocketAddrV4};

/// LCM's own default URL (what `lcm_create(NULL)` uses).
pub const DEFAULT_URL: &str = "udpm://239.255.76.67:7667?ttl=0";
/// Magic of a one-datagram message ("LC02").
pub const MAGIC_SHORT: u32 = 0x4c43_3032;
/// Magic of a fragment of a large message ("LC03").
pub const MAGIC_LONG: u32 = 0x4c43_3033;
/// Most bytes of channel, NUL and payload in a one-datagram message.
pub const SHORT_MESSAGE_MAX_SIZE: usize = 65_499;
/// Most bytes after the header of a fragment (fragment 0: channel and NUL included).
pub const FRAGMENT_MAX_PAYLOAD: usize = 65_487;
/// The longest channel name LCM accepts.
pub const MAX_CHANNEL_LEN: usize = 63;
/// Bytes of the `LC02` header (magic, seqno).
pub const SHORT_HEADER_LEN: usize = 8;
/// Bytes of the `LC03` header (magic, seqno, size, offset, number, count).
pub const LONG_HEADER_LEN: usize = 20;
/// LCM's default port, when a URL names none.
const DEFAULT_PORT: u16 = 7667;

/// Where to publish: a multicast group, a port and the TTL.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UdpmUrl {
    /// The multicast group (224.0.0.0/4).
    pub group: Ipv4Addr,
    /// The UDP port.
    pub port: u16,
    /// Multicast TTL: 0 stays on this host, 1 on the local network.
    pub ttl: u8,
}

impl Default for UdpmUrl {
    fn default() -> Self {
        Self {
            group: Ipv4Addr::new(239, 255, 76, 67),
            port: DEFAULT_PORT,
            ttl: 0,
        }
    }
}

impl std::fmt::Display for UdpmUrl {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "udpm://{}:{}?ttl={}", self.group, self.port, self.ttl)
    }
}

impl UdpmUrl {
    /// Parses `udpm://GROUP[:PORT][?OPTIONS]` as LCM does: an empty address is LCM's
    /// default group and port, a missing port is 7667; options are `ttl` (0..=255,
    /// default 0), and `recv_buf_size` and `transmit_only`, which only receivers (and
    /// old LCM) read and are accepted so that one URL serves both ends. Anything else
    /// is refused with the reason (clap names the flag).
    pub fn parse(s: &str) -> Result<Self, String> {
        let bad = |why: String| format!("`{s}` is not an LCM multicast URL: {why}");
        let rest = s.strip_prefix("udpm://").ok_or_else(|| {
            bad("it must start with udpm:// (the only LCM transport botlab speaks)".into())
        })?;
        let (network, options) = rest.split_once('?').unwrap_or((rest, ""));
        let mut url = Self::default();
        if !network.is_empty() {
            let (host, port) = match network.split_once(':') {
                Some((h, p)) => (h, Some(p)),
                None => (network, None),
            };
            url.group = host
                .parse()
                .map_err(|_| bad(format!("`{host}` is not an IPv4 address")))?;
            if !url.group.is_multicast() {
                return Err(bad(format!(
                    "{} is not a multicast group (224.0.0.0 to 239.255.255.255)",
                    url.group
                )));
            }
            if let Some(p) = port {
                url.port = p
                    .parse()
                    .map_err(|_| bad(format!("`{p}` is not a port (0 to 65535)")))?;
            }
        }
        for option in options.split('&').filter(|o| !o.is_empty()) {
            let (key, value) = option
                .split_once('=')
                .ok_or_else(|| bad(format!("option `{option}` has no `=value`")))?;
            match key {
                "ttl" => {
                    url.ttl = value
                        .parse()
                        .map_err(|_| bad(format!("ttl `{value}` is not 0 to 255")))?;
                }
                "recv_buf_size" => {
                    value
                        .parse::<u32>()
                        .map_err(|_| bad(format!("recv_buf_size `{value}` is not a size")))?;
                }
                "transmit_only" => {}
                _ => {
                    return Err(bad(format!(
                        "unknown option `{key}` (known: ttl, recv_buf_size, transmit_only)"
                    )));
                }
            }
        }
        Ok(url)
    }

    /// The group and port as a socket address.
    pub fn addr(&self) -> SocketAddrV4 {
        SocketAddrV4::new(self.group, self.port)
    }
}

/// Why a message cannot be sent.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum PackError {
    /// Empty, longer than [`MAX_CHANNEL_LEN`] or holding a NUL.
    #[error("channel {0:?} is not an LCM channel name (1 to 63 bytes, no NUL)")]
    BadChannel(String),
    /// More than 65535 fragments (about 4 GB).
    #[error("a {0}-byte message needs more than 65535 fragments")]
    TooLarge(usize),
}

/// The datagrams of one message, in sending order.
pub fn datagrams(seqno: u32, channel: &str, payload: &[u8]) -> Result<Vec<Vec<u8>>, PackError> {
    pack(
        seqno,
        channel,
        payload,
        SHORT_MESSAGE_MAX_SIZE,
        FRAGMENT_MAX_PAYLOAD,
    )
}

/// [`datagrams`] with the two size limits given (tests use small ones; a fragment must
/// hold more than the longest channel and its NUL).
fn pack(
    seqno: u32,
    channel: &str,
    payload: &[u8],
    short_max: usize,
    fragment_max: usize,
) -> Result<Vec<Vec<u8>>, PackError> {
    debug_assert!(fragment_max > MAX_CHANNEL_LEN + 1);
    let name = channel.as_bytes();
    if name.is_empty() || name.len() > MAX_CHANNEL_LEN || name.contains(&0) {
        return Err(PackError::BadChannel(channel.into()));
    }
    let whole = name.len() + 1 + payload.len();
    if whole <= short_max {
        let mut d = Vec::with_capacity(SHORT_HEADER_LEN + whole);
        d.extend_from_slice(&MAGIC_SHORT.to_be_bytes());
        d.extend_from_slice(&seqno.to_be_bytes());
        d.extend_from_slice(name);
        d.push(0);
        d.extend_from_slice(payload);
        return Ok(vec![d]);
    }
    let count = whole.div_ceil(fragment_max);
    let (Ok(count16), Ok(size32)) = (u16::try_from(count), u32::try_from(payload.len())) else {
        return Err(PackError::TooLarge(payload.len()));
    };
    let mut out = Vec::with_capacity(count);
    let mut offset = 0usize;
    for number in 0..count16 {
        let room = if number == 0 {
            fragment_max - (name.len() + 1)
        } else {
            fragment_max
        };
        let chunk = &payload[offset..(offset + room).min(payload.len())];
        let mut d = Vec::with_capacity(LONG_HEADER_LEN + fragment_max);
        d.extend_from_slice(&MAGIC_LONG.to_be_bytes());
        d.extend_from_slice(&seqno.to_be_bytes());
        d.extend_from_slice(&size32.to_be_bytes());
        // The offset fits: it is below the payload size, a u32.
        d.extend_from_slice(&(offset as u32).to_be_bytes());
        d.extend_from_slice(&number.to_be_bytes());
        d.extend_from_slice(&count16.to_be_bytes());
        if number == 0 {
            d.extend_from_slice(name);
            d.push(0);
        }
        d.extend_from_slice(chunk);
        offset += chunk.len();
        out.push(d);
    }
    Ok(out)
}

/// The channel and payload of a whole-message datagram (`LC02`); `None` for a
/// fragment (`LC03`) or anything that is not an LCM datagram.
pub fn short_message(datagram: &[u8]) -> Option<(&str, &[u8])> {
    let magic = u32::from_be_bytes(datagram.get(..4)?.try_into().ok()?);
    if magic != MAGIC_SHORT {
        return None;
    }
    let rest = datagram.get(SHORT_HEADER_LEN..)?;
    let nul = rest
        .iter()
        .take(MAX_CHANNEL_LEN + 1)
        .position(|&b| b == 0)?;
    let channel = std::str::from_utf8(&rest[..nul]).ok()?;
    (!channel.is_empty()).then_some((channel, &rest[nul + 1..]))
}

/// A receiver's reading of datagrams, as LCM's (`_recv_short_message`,
/// `_recv_message_fragment`): the message of each sequence number once all its
/// fragments are in, in any order. For the tests of both ends.
#[cfg(test)]
pub(crate) mod reassemble {
    use std::collections::HashMap;

    use super::{LONG_HEADER_LEN, MAGIC_LONG, MAGIC_SHORT, SHORT_HEADER_LEN};

    fn u32_at(d: &[u8], at: usize) -> u32 {
        u32::from_be_bytes(d[at..at + 4].try_into().unwrap())
    }

    fn u16_at(d: &[u8], at: usize) -> u16 {
        u16::from_be_bytes(d[at..at + 2].try_into().unwrap())
    }

    /// Splits at the first NUL: (channel, the rest).
    fn channel(d: &[u8]) -> (String, &[u8]) {
        let n = d.iter().position(|&b| b == 0).expect("channel NUL");
        (String::from_utf8(d[..n].to_vec()).unwrap(), &d[n + 1..])
    }

    /// A partly received message: channel, data, fragments still missing.
    type Partial = (Option<String>, Vec<u8>, u16);

    /// Every whole message in the datagrams: (seqno, channel, payload), completed order.
    pub(crate) fn messages(datagrams: &[Vec<u8>]) -> Vec<(u32, String, Vec<u8>)> {
        let mut out = Vec::new();
        let mut partial: HashMap<u32, Partial> = HashMap::new();
        for d in datagrams {
            let seqno = u32_at(d, 4);
            match u32_at(d, 0) {
                MAGIC_SHORT => {
                    let (ch, data) = channel(&d[SHORT_HEADER_LEN..]);
                    out.push((seqno, ch, data.to_vec()));
                }
                MAGIC_LONG => {
                    let size = u32_at(d, 8) as usize;
                    let offset = u32_at(d, 12) as usize;
                    let (number, count) = (u16_at(d, 16), u16_at(d, 18));
                    let mut body = &d[LONG_HEADER_LEN..];
                    let entry = partial
                        .entry(seqno)
                        .or_insert_with(|| (None, vec![0; size], count));
                    if number == 0 {
                        let (ch, rest) = channel(body);
                        entry.0 = Some(ch);
                        body = rest;
                    }
                    entry.1[offset..offset + body.len()].copy_from_slice(body);
                    entry.2 -= 1;
                    if entry.2 == 0 {
                        let (ch, data, _) = partial.remove(&seqno).unwrap();
                        out.push((seqno, ch.expect("fragment 0 names the channel"), data));
                    }
                }
                m => panic!("bad magic {m:#x}"),
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn urls_parse_as_lcm_reads_them() {
        assert_eq!(UdpmUrl::parse(DEFAULT_URL), Ok(UdpmUrl::default()));
        assert_eq!(UdpmUrl::parse("udpm://"), Ok(UdpmUrl::default()));
        let u = UdpmUrl::parse("udpm://239.1.2.3?ttl=1&recv_buf_size=4194304").unwrap();
        assert_eq!(
            (u.group, u.port, u.ttl),
            (Ipv4Addr::new(239, 1, 2, 3), 7667, 1)
        );
        assert_eq!(
            UdpmUrl::parse("udpm://224.0.0.251:9000")
                .unwrap()
                .to_string(),
            "udpm://224.0.0.251:9000?ttl=0"
        );
        assert_eq!(UdpmUrl::default().to_string(), DEFAULT_URL);
    }

    #[test]
    fn bad_urls_say_what_is_wrong() {
        for (url, why) in [
            ("tcpq://127.0.0.1:7700", "must start with udpm://"),
            ("udpm://10.0.0.1:7667", "not a multicast group"),
            ("udpm://239.255.76.67:99999", "not a port"),
            ("udpm://lcm.local:7667", "not an IPv4 address"),
            ("udpm://239.255.76.67:7667?ttl=300", "ttl `300`"),
            ("udpm://239.255.76.67:7667?ttl", "has no `=value`"),
            ("udpm://239.255.76.67:7667?tll=1", "unknown option `tll`"),
            ("drive_square.log", "must start with udpm://"),
        ] {
            let e = UdpmUrl::parse(url).unwrap_err();
            assert!(e.contains(why) && e.contains(url), "{url}: {e}");
        }
    }

    #[test]
    fn a_small_message_is_one_lc02_datagram() {
        let d = datagrams(0x0102_0304, "SLAM_POSE", &[9, 8, 7]).unwrap();
        assert_eq!(d.len(), 1);
        #[rustfmt::skip]
        assert_eq!(d[0], [
            0x4c, 0x43, 0x30, 0x32, 1, 2, 3, 4,
            b'S', b'L', b'A', b'M', b'_', b'P', b'O', b'S', b'E', 0, 9, 8, 7,
        ]);
        // The largest short message: channel, NUL and payload fill the limit exactly.
        let full = vec![1u8; SHORT_MESSAGE_MAX_SIZE - 2];
        let d = datagrams(0, "A", &full).unwrap();
        assert_eq!((d.len(), d[0].len()), (1, 65_507));
        assert_eq!(datagrams(0, "AB", &full).unwrap().len(), 2);
    }

    #[test]
    fn a_large_message_is_lc03_fragments_laid_out_as_lcm_sends_them() {
        let payload: Vec<u8> = (0..150_000u32).map(|i| (i % 251) as u8).collect();
        let d = datagrams(7, "SLAM_MAP", &payload).unwrap();
        // 9 + 150000 bytes over 65487 per fragment: 3 fragments.
        assert_eq!(d.len(), 3);
        let first_data = FRAGMENT_MAX_PAYLOAD - 9;
        for (i, frag) in d.iter().enumerate() {
            assert!(frag.len() <= LONG_HEADER_LEN + FRAGMENT_MAX_PAYLOAD);
            assert_eq!(&frag[0..4], b"LC03");
            assert_eq!(&frag[4..8], &7u32.to_be_bytes());
            assert_eq!(&frag[8..12], &150_000u32.to_be_bytes(), "payload size");
            let offset = [0, first_data, first_data + FRAGMENT_MAX_PAYLOAD][i];
            assert_eq!(&frag[12..16], &(offset as u32).to_be_bytes(), "offset {i}");
            assert_eq!(&frag[16..18], &(i as u16).to_be_bytes(), "number");
            assert_eq!(&frag[18..20], &3u16.to_be_bytes(), "count");
        }
        assert_eq!(
            &d[0][20..29],
            b"SLAM_MAP\0",
            "the channel only in fragment 0"
        );
        assert_eq!(d[0].len(), 65_507);
        assert_eq!(&d[0][29..35], &payload[..6]);
        assert_eq!(&d[1][20..24], &payload[first_data..first_data + 4]);
        assert_eq!(d[2].len(), 20 + 150_000 - first_data - FRAGMENT_MAX_PAYLOAD);
    }

    #[test]
    fn fragments_reassemble_in_any_order() {
        let payload: Vec<u8> = (0..1000u32).map(|i| (i * 7) as u8).collect();
        // Small limits: many fragments, the last one short.
        let mut d = pack(41, "LIDAR", &payload, 100, 80).unwrap();
        assert_eq!(d.len(), (6 + 1000usize).div_ceil(80));
        let small = pack(42, "ODOMETRY", &[1, 2], 100, 80).unwrap();
        d.reverse();
        d.insert(3, small[0].clone());
        let got = reassemble::messages(&d);
        assert_eq!(got.len(), 2);
        assert_eq!(got[0], (42, "ODOMETRY".into(), vec![1, 2]));
        assert_eq!(got[1], (41, "LIDAR".into(), payload));
    }

    #[test]
    fn bad_channels_are_refused() {
        for ch in ["", "A\0B", &"C".repeat(64)] {
            assert!(matches!(
                datagrams(0, ch, &[]),
                Err(PackError::BadChannel(_))
            ));
        }
        assert!(datagrams(0, &"C".repeat(63), &[]).is_ok());
        // 65535 fragments at most: 80 bytes a fragment carry 5.2 MB, not 6 MB.
        let big = vec![0u8; 6_000_000];
        assert_eq!(
            pack(0, "A", &big, 100, 80).unwrap_err(),
            PackError::TooLarge(6_000_000)
        );
        assert_eq!(
            pack(0, "A", &big[..5_000_000], 100, 80).unwrap().len(),
            62_501
        );
    }

    #[test]
    fn whole_message_datagrams_read_back_and_fragments_do_not() {
        let d = datagrams(7, "CONTROLLER_PATH", &[1, 2, 3]).unwrap();
        assert_eq!(
            short_message(&d[0]),
            Some(("CONTROLLER_PATH", &[1u8, 2, 3][..]))
        );
        let big = datagrams(8, "SLAM_MAP", &vec![0u8; 100_000]).unwrap();
        assert!(big.len() > 1 && short_message(&big[0]).is_none());
        assert_eq!(short_message(b"LC02"), None);
        assert_eq!(short_message(b"XXXX\0\0\0\0A\0"), None);
        let mut no_nul = d[0].clone();
        no_nul.truncate(12);
        assert_eq!(short_message(&no_nul), None);
    }
}

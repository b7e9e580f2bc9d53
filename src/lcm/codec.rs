//! The LCM message encoding shared by every course type: the 8-byte fingerprint check,
//! big-endian primitives, and array counts that are checked before anything is
//! allocated.
//!
//! Format (LCM type specification; `../shared/data/README.md`, "LCM event log format"):
//! a message is its type's fingerprint (u64, big-endian) followed by the members in
//! declaration order, big-endian; a variable array has no count of its own, the earlier
//! count member gives it; a nested struct is encoded without its fingerprint.

/// Why a message could not be decoded. Offsets are bytes from the start of the message
/// (the fingerprint is at 0).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// The message is another type (or corrupt).
    #[error("{type_name}: wrong fingerprint {found:#018x}, expected {expected:#018x}")]
    WrongFingerprint {
        /// The type asked for.
        type_name: &'static str,
        /// Its fingerprint.
        expected: u64,
        /// The fingerprint in the message.
        found: u64,
    },
    /// The message ends inside a member.
    #[error(
        "{type_name}: truncated at byte offset {offset}: needs {needed} more bytes, message is {len} bytes"
    )]
    Truncated {
        /// The type being decoded.
        type_name: &'static str,
        /// Where the member starts.
        offset: usize,
        /// Bytes the member needs.
        needed: usize,
        /// Length of the message.
        len: usize,
    },
    /// A count member is negative.
    #[error("{type_name}: negative count {field} = {count} at byte offset {offset}")]
    NegativeCount {
        /// The type being decoded.
        type_name: &'static str,
        /// The count member.
        field: &'static str,
        /// Its value.
        count: i32,
        /// Where it is.
        offset: usize,
    },
    /// A count asks for more elements than the rest of the message holds.
    #[error(
        "{type_name}: count {field} = {count} at byte offset {offset} needs {needed} bytes, only {remaining} remain"
    )]
    CountTooLarge {
        /// The type being decoded.
        type_name: &'static str,
        /// The count member.
        field: &'static str,
        /// Its value.
        count: i32,
        /// Where it is.
        offset: usize,
        /// Bytes its elements need.
        needed: usize,
        /// Bytes left after it.
        remaining: usize,
    },
    /// Bytes are left after the last member: the data is not this type.
    #[error("{type_name}: {extra} unexpected bytes after the message end at byte offset {offset}")]
    TrailingBytes {
        /// The type being decoded.
        type_name: &'static str,
        /// Where the message should have ended.
        offset: usize,
        /// How many bytes follow.
        extra: usize,
    },
    /// Members disagree with each other (e.g. a grid's `num_cells != width * height`).
    #[error("{type_name}: inconsistent message: {what}")]
    Inconsistent {
        /// The type.
        type_name: &'static str,
        /// What disagrees.
        what: String,
    },
}

/// A `utime` (µs) in seconds.
pub fn utime_to_seconds(utime: i64) -> f64 {
    utime as f64 * 1e-6
}

/// Seconds as a `utime` (µs), rounded (saturating for times beyond ±292 000 years).
pub fn seconds_to_utime(t: f64) -> i64 {
    (t * 1e6).round() as i64
}

/// A cursor over one message's bytes. Every read is bounds-checked and reports the
/// offset; nothing here can panic on any input.
#[derive(Clone, Debug)]
pub struct Decoder<'a> {
    buf: &'a [u8],
    pos: usize,
    type_name: &'static str,
}

macro_rules! read_be {
    ($(#[$doc:meta] $name:ident -> $t:ty;)*) => {$(
        #[$doc]
        pub fn $name(&mut self) -> Result<$t, DecodeError> {
            Ok(<$t>::from_be_bytes(self.take::<{ size_of::<$t>() }>()?))
        }
    )*};
}

impl<'a> Decoder<'a> {
    /// A cursor at the start of `buf`, decoding `type_name` (named in errors).
    pub fn new(buf: &'a [u8], type_name: &'static str) -> Self {
        Self {
            buf,
            pos: 0,
            type_name,
        }
    }

    /// Current offset from the start of the message.
    pub fn offset(&self) -> usize {
        self.pos
    }

    fn take<const N: usize>(&mut self) -> Result<[u8; N], DecodeError> {
        let bytes: Option<[u8; N]> = self
            .buf
            .get(self.pos..self.pos + N)
            .and_then(|s| s.try_into().ok());
        let bytes = bytes.ok_or(DecodeError::Truncated {
            type_name: self.type_name,
            offset: self.pos,
            needed: N,
            len: self.buf.len(),
        })?;
        self.pos += N;
        Ok(bytes)
    }

    read_be! {
        /// Reads an `int8_t`.
        i8 -> i8;
        /// Reads an `int16_t`.
        i16 -> i16;
        /// Reads an `int32_t`.
        i32 -> i32;
        /// Reads an `int64_t`.
        i64 -> i64;
        /// Reads a `float`.
        f32 -> f32;
        /// Reads a `double`.
        f64 -> f64;
        /// Reads a fingerprint.
        u64 -> u64;
    }

    /// Reads and checks the leading fingerprint.
    pub fn fingerprint(&mut self, expected: u64) -> Result<(), DecodeError> {
        let found = self.u64()?;
        if found != expected {
            return Err(DecodeError::WrongFingerprint {
                type_name: self.type_name,
                expected,
                found,
            });
        }
        Ok(())
    }

    /// Reads an `int32_t` count of arrays whose elements take `bytes_per_element` in all
    /// (the sum over every array the count sizes). Refuses negative counts and counts the
    /// rest of the message cannot hold, so a corrupt count never drives an allocation.
    pub fn count(
        &mut self,
        field: &'static str,
        bytes_per_element: usize,
    ) -> Result<usize, DecodeError> {
        let offset = self.pos;
        let count = self.i32()?;
        let n = usize::try_from(count).map_err(|_| DecodeError::NegativeCount {
            type_name: self.type_name,
            field,
            count,
            offset,
        })?;
        let remaining = self.buf.len().saturating_sub(self.pos);
        let needed = n.saturating_mul(bytes_per_element);
        if needed > remaining {
            return Err(DecodeError::CountTooLarge {
                type_name: self.type_name,
                field,
                count,
                offset,
                needed,
                remaining,
            });
        }
        Ok(n)
    }

    /// Reads a `string`: an `int32_t` length that counts the trailing NUL, the bytes, the
    /// NUL. Refuses a length the message cannot hold, a missing NUL and text that is not
    /// UTF-8.
    pub fn string(&mut self, field: &'static str) -> Result<String, DecodeError> {
        let offset = self.pos;
        let n = self.count(field, 1)?;
        let bytes = &self.buf[self.pos..self.pos + n];
        let inconsistent = |what: String| DecodeError::Inconsistent {
            type_name: self.type_name,
            what,
        };
        let Some((&0, text)) = bytes.split_last() else {
            return Err(inconsistent(format!(
                "string {field} at byte offset {offset} does not end in NUL"
            )));
        };
        let text = std::str::from_utf8(text)
            .map_err(|_| {
                inconsistent(format!(
                    "string {field} at byte offset {offset} is not UTF-8"
                ))
            })?
            .to_string();
        self.pos += n;
        Ok(text)
    }

    /// Reads a `boolean` (one byte, 0 or 1; any other value is true, as lcm-gen's
    /// decoders read it).
    pub fn boolean(&mut self) -> Result<bool, DecodeError> {
        Ok(self.i8()? != 0)
    }

    /// Reads `n` elements with `read` (after [`Decoder::count`] has vouched for `n`).
    pub fn array<T>(
        &mut self,
        n: usize,
        mut read: impl FnMut(&mut Self) -> Result<T, DecodeError>,
    ) -> Result<Vec<T>, DecodeError> {
        let mut out = Vec::with_capacity(n.min(self.buf.len()));
        for _ in 0..n {
            out.push(read(self)?);
        }
        Ok(out)
    }

    /// Ends decoding: the whole message must have been read.
    pub fn finish(self) -> Result<(), DecodeError> {
        let extra = self.buf.len().saturating_sub(self.pos);
        if extra > 0 {
            return Err(DecodeError::TrailingBytes {
                type_name: self.type_name,
                offset: self.pos,
                extra,
            });
        }
        Ok(())
    }
}

/// Appends big-endian primitives to a message under construction.
pub trait Encoder {
    /// Appends any big-endian bytes.
    fn put(&mut self, bytes: &[u8]);
    /// Appends an `int32_t` count, capped at `i32::MAX` (LCM's limit); returns the number
    /// of elements to write so count and data always agree.
    fn put_count(&mut self, len: usize) -> usize {
        let n = len.min(i32::MAX as usize);
        self.put(&(n as i32).to_be_bytes());
        n
    }
    /// Appends a `string` (length with the NUL, bytes, NUL); text past an inner NUL is
    /// cut, as C readers would stop there.
    fn put_string(&mut self, s: &str) {
        let s = s.split('\0').next().unwrap_or_default();
        let s = &s.as_bytes()[..s.len().min(i32::MAX as usize - 1)];
        self.put(&((s.len() + 1) as i32).to_be_bytes());
        self.put(s);
        self.put(&[0]);
    }
}

impl Encoder for Vec<u8> {
    fn put(&mut self, bytes: &[u8]) {
        self.extend_from_slice(bytes);
    }
}

/// A course message type: its LCM name, fingerprint and member encoding.
pub trait LcmMessage: Sized {
    /// The LCM type name (as in `assets/lcmtypes/<name>.lcm`).
    const TYPE_NAME: &'static str;
    /// The type's fingerprint (README table; verified against the `.lcm` files in tests).
    const FINGERPRINT: u64;

    /// Reads the members (no fingerprint: this is also the nested encoding).
    fn decode_members(d: &mut Decoder<'_>) -> Result<Self, DecodeError>;

    /// Appends the members (no fingerprint).
    fn encode_members(&self, out: &mut Vec<u8>);

    /// Decodes a whole message: fingerprint, members, and nothing after them.
    fn decode(data: &[u8]) -> Result<Self, DecodeError> {
        let mut d = Decoder::new(data, Self::TYPE_NAME);
        d.fingerprint(Self::FINGERPRINT)?;
        let msg = Self::decode_members(&mut d)?;
        d.finish()?;
        Ok(msg)
    }

    /// Encodes a whole message, fingerprint first.
    fn encode(&self) -> Vec<u8> {
        let mut out = Vec::new();
        out.put(&Self::FINGERPRINT.to_be_bytes());
        self.encode_members(&mut out);
        out
    }
}

/// Reads `int64_t utime; int32_t count; T items[count]` with nested `T` (the shape of
/// `particles_t` and `robot_path_t`); `bytes_per_element` is `T`'s encoded size.
pub fn decode_stamped_list<T: LcmMessage>(
    d: &mut Decoder<'_>,
    count_field: &'static str,
    bytes_per_element: usize,
) -> Result<(i64, Vec<T>), DecodeError> {
    let utime = d.i64()?;
    let n = d.count(count_field, bytes_per_element)?;
    Ok((utime, d.array(n, T::decode_members)?))
}

/// Writes the shape [`decode_stamped_list`] reads.
pub fn encode_stamped_list<T: LcmMessage>(out: &mut Vec<u8>, utime: i64, items: &[T]) {
    out.put(&utime.to_be_bytes());
    let n = out.put_count(items.len());
    items.iter().take(n).for_each(|p| p.encode_members(out));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primitives_are_big_endian_and_bounds_checked() {
        let bytes = [0x01, 0x02, 0xFF, 0xFE, 0x3F, 0x80, 0x00, 0x00];
        let mut d = Decoder::new(&bytes, "t");
        assert_eq!(d.i16().unwrap(), 0x0102);
        assert_eq!(d.i16().unwrap(), -2);
        assert_eq!(d.f32().unwrap(), 1.0);
        assert_eq!(
            d.i8().unwrap_err(),
            DecodeError::Truncated {
                type_name: "t",
                offset: 8,
                needed: 1,
                len: 8
            }
        );
    }

    #[test]
    fn counts_are_checked_before_allocation() {
        let neg = (-3i32).to_be_bytes();
        assert!(matches!(
            Decoder::new(&neg, "t").count("n", 4),
            Err(DecodeError::NegativeCount { count: -3, .. })
        ));
        let mut huge = i32::MAX.to_be_bytes().to_vec();
        huge.extend_from_slice(&[0; 8]);
        let err = Decoder::new(&huge, "t").count("n", 20).unwrap_err();
        assert_eq!(
            err.to_string(),
            "t: count n = 2147483647 at byte offset 0 needs 42949672940 bytes, only 8 remain"
        );
        let mut two = 2i32.to_be_bytes().to_vec();
        two.extend_from_slice(&[0, 1, 0, 2]);
        let mut d = Decoder::new(&two, "t");
        let n = d.count("n", 2).unwrap();
        assert_eq!(d.array(n, Decoder::i16).unwrap(), vec![1, 2]);
        d.finish().unwrap();
    }

    #[test]
    fn fingerprint_and_trailing_bytes() {
        let mut b = 0x1122_3344_5566_7788u64.to_be_bytes().to_vec();
        b.push(9);
        let mut d = Decoder::new(&b, "t");
        assert_eq!(
            d.clone().fingerprint(1).unwrap_err(),
            DecodeError::WrongFingerprint {
                type_name: "t",
                expected: 1,
                found: 0x1122_3344_5566_7788
            }
        );
        d.fingerprint(0x1122_3344_5566_7788).unwrap();
        assert_eq!(
            d.finish().unwrap_err(),
            DecodeError::TrailingBytes {
                type_name: "t",
                offset: 8,
                extra: 1
            }
        );
    }

    #[test]
    fn strings_carry_their_nul_and_are_checked() {
        let mut b = Vec::new();
        b.put_string("current.map");
        assert_eq!(&b[..4], &12i32.to_be_bytes());
        assert_eq!(*b.last().unwrap(), 0);
        let mut d = Decoder::new(&b, "t");
        assert_eq!(d.string("map").unwrap(), "current.map");
        d.finish().unwrap();
        let mut no_nul = b.clone();
        *no_nul.last_mut().unwrap() = b'x';
        assert!(Decoder::new(&no_nul, "t").string("map").is_err());
        let mut long = b.clone();
        long[3] = 200;
        assert!(Decoder::new(&long, "t").string("map").is_err());
        assert!(Decoder::new(&[0, 0, 0, 0], "t").string("map").is_err());
    }
}

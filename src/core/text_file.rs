//! Reading a text file whose invalid UTF-8 is reported at its place.
//!
//! `std::fs::read_to_string` refuses a file with a stray non-UTF-8 byte as "stream did
//! not contain valid UTF-8", with no place; every text reader of botlab reads through
//! [`read_to_string`] instead, whose error says the line and byte offset, so the
//! reader's own error (which adds the file name) names the file and place.

use std::io;
use std::path::Path;

/// The file's text; invalid UTF-8 is an [`io::ErrorKind::InvalidData`] error naming the
/// 1-based line and the byte offset of the first bad byte.
pub fn read_to_string(path: impl AsRef<Path>) -> io::Result<String> {
    String::from_utf8(std::fs::read(path)?).map_err(|e| utf8_error(e.as_bytes(), e.utf8_error()))
}

/// Bytes as text, with the error of [`read_to_string`] (for text already in memory).
pub fn utf8(bytes: &[u8]) -> io::Result<&str> {
    std::str::from_utf8(bytes).map_err(|e| utf8_error(bytes, e))
}

/// The error for `bytes` whose UTF-8 fails at `e`.
fn utf8_error(bytes: &[u8], e: std::str::Utf8Error) -> io::Error {
    let at = e.valid_up_to();
    let line = 1 + bytes[..at].iter().filter(|&&b| b == b'\n').count();
    io::Error::new(
        io::ErrorKind::InvalidData,
        format!(
            "line {line}, byte offset {at}: byte {:#04x} is not UTF-8",
            bytes[at]
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_utf8_names_line_and_byte_offset() {
        let dir = std::env::temp_dir().join(format!("botlab-text-file-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("bad.txt");
        std::fs::write(&f, b"ok\nfine \xe9t\xe9\n").unwrap();
        let e = read_to_string(&f).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidData);
        assert_eq!(
            e.to_string(),
            "line 2, byte offset 8: byte 0xe9 is not UTF-8"
        );
        assert_eq!(
            utf8(b"\xff").unwrap_err().to_string(),
            "line 1, byte offset 0: byte 0xff is not UTF-8"
        );
        std::fs::write(&f, "h\u{e9}llo\n").unwrap();
        assert_eq!(read_to_string(&f).unwrap(), "h\u{e9}llo\n");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

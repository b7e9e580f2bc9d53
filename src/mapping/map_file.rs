//! The course's `.map` text format: read, write, and the exact bytes of its writer.
//!
//! Format (ROB 550 botlab, `OccupancyGrid::saveToFile` / `loadFromFile`; described in
//! `shared/data/README.md`, section ".map format"):
//!
//! ```text
//! origin_x origin_y width height meters_per_cell
//! v(0,0) v(1,0) ... v(width-1,0)
//! ...                                  (height rows, row y = 0 first)
//! ```
//!
//! every `v` an int8 log odds. The course writer puts a space after *every* value
//! (so each row ends in `" \n"`), ends the header with a bare `"\n"`, and prints the
//! header doubles with C++'s default `ostream` formatting (`%g`, 6 significant digits:
//! `-5`, `-7.5`, `0.05`). [`format_map`] reproduces those bytes.
//!
//! The reader is line based where the C++ one (`in >> value`) was not: line 1 is the
//! header and line `y + 2` is row y, so an error can say which line and row is wrong.
//! Any ASCII whitespace separates values (tabs and `\r\n` are fine); blank lines after
//! the last row are allowed, anything else there is an error. It scans bytes in place
//! (no allocation per value): the course files are up to 450 KB.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use super::grid::{GridGeometry, OccupancyGrid};

/// Why a map file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum MapFileError {
    /// The file could not be read or written.
    #[error("{}: {err}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        err: io::Error,
    },
    /// The text is not a valid map.
    #[error("{file}:{line}: {problem}")]
    Parse {
        /// The file name given to the parser.
        file: String,
        /// The 1-based line (the header is line 1, row y is line y + 2).
        line: usize,
        /// What is wrong on that line.
        problem: MapProblem,
    },
}

/// What is wrong with a line of a map file.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum MapProblem {
    /// The text is empty or its first line is blank.
    #[error("missing header `origin_x origin_y width height meters_per_cell`")]
    MissingHeader,
    /// The header does not have exactly five fields.
    #[error(
        "header has {found} fields, expected 5 (`origin_x origin_y width height meters_per_cell`)"
    )]
    HeaderFieldCount {
        /// How many fields it has.
        found: usize,
    },
    /// A header field does not hold a valid value.
    #[error("header field {field} is `{text}`, expected {expected}")]
    BadHeaderField {
        /// The field's name (`origin_x`, `width`, ...).
        field: &'static str,
        /// Its text.
        text: String,
        /// What it should be.
        expected: &'static str,
    },
    /// A row has too few or too many values.
    #[error("row y={row} has {found} values, expected {expected} (the header's width)")]
    RowLength {
        /// The row (y).
        row: usize,
        /// The header's width.
        expected: usize,
        /// How many values the line holds.
        found: usize,
    },
    /// A value is not an integer.
    #[error("row y={row}, column x={column}: `{text}` is not an integer")]
    NotAnInteger {
        /// The row (y).
        row: usize,
        /// The column (x).
        column: usize,
        /// The value's text.
        text: String,
    },
    /// A value is an integer outside the int8 range.
    #[error("row y={row}, column x={column}: {text} is outside the int8 range -128..=127")]
    OutOfRange {
        /// The row (y).
        row: usize,
        /// The column (x).
        column: usize,
        /// The value's text.
        text: String,
    },
    /// The text ends before the header's count of rows.
    #[error("the file ends after {found} rows, the header says {expected}")]
    MissingRows {
        /// The header's height.
        expected: usize,
        /// Rows read.
        found: usize,
    },
    /// Something other than whitespace follows the last row.
    #[error("`{text}` after the last row")]
    TrailingGarbage {
        /// The first token found there (cut to 40 bytes).
        text: String,
    },
}

/// The header's fields, in file order.
const HEADER_FIELDS: [&str; 5] = ["origin_x", "origin_y", "width", "height", "meters_per_cell"];

/// Parses the text of a `.map` file; `source` names it in errors.
pub fn parse_map(text: &str, source: &str) -> Result<OccupancyGrid, MapFileError> {
    parse_map_bytes(text.as_bytes(), source)
}

/// Reads and parses a `.map` file.
pub fn read_map(path: &Path) -> Result<OccupancyGrid, MapFileError> {
    let bytes = fs::read(path).map_err(|err| MapFileError::Io {
        path: path.to_path_buf(),
        err,
    })?;
    // Bytes, not a String: a stray non-UTF-8 byte is then reported as a bad value on
    // its line instead of failing the whole file without a line number.
    parse_map_bytes(&bytes, &path.display().to_string())
}

/// The text of a grid in the course's `.map` format, byte for byte as the course wrote it.
///
/// The header's doubles are printed like C++ `ostream << double` ([`format_cpp_double`]),
/// so an origin or resolution that needs more than 6 significant digits is rounded, as
/// it was by the course code.
pub fn format_map(grid: &OccupancyGrid) -> String {
    let g = &grid.geometry;
    // At most 5 bytes a value ("-128 ") plus a newline a row.
    let mut out = String::with_capacity(64 + grid.cells.len() * 5 + g.height);
    out.push_str(&format!(
        "{} {} {} {} {}\n",
        format_cpp_double(g.origin_x),
        format_cpp_double(g.origin_y),
        g.width,
        g.height,
        format_cpp_double(g.meters_per_cell)
    ));
    if g.width > 0 {
        for row in grid.cells.chunks(g.width) {
            for &v in row {
                push_i8(&mut out, v);
                out.push(' ');
            }
            out.push('\n');
        }
    }
    out
}

/// Writes a grid as a `.map` file ([`format_map`]).
pub fn write_map(grid: &OccupancyGrid, path: &Path) -> Result<(), MapFileError> {
    fs::write(path, format_map(grid)).map_err(|err| MapFileError::Io {
        path: path.to_path_buf(),
        err,
    })
}

/// Formats a double as C++ `ostream << double` does with default flags, i.e. printf
/// `%g` with precision 6: at most 6 significant digits, trailing zeros dropped, and
/// exponent notation (`1e-05`, `1.23457e+06`) below 1e-4 or from 1e6 on.
pub fn format_cpp_double(v: f64) -> String {
    const PRECISION: i32 = 6;
    if v.is_nan() {
        return "nan".to_string();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf" } else { "-inf" }.to_string();
    }
    // %g picks its style from the exponent of the value rounded to PRECISION digits,
    // which is what `{:.5e}` prints (both round half to even on the exact binary value).
    let sci = format!("{:.*e}", (PRECISION - 1) as usize, v);
    let (mantissa, exp) = sci.split_once('e').unwrap_or((&sci, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    if (-4..PRECISION).contains(&exp) {
        let fixed = format!("{:.*}", (PRECISION - 1 - exp) as usize, v);
        strip_fraction_zeros(&fixed).to_string()
    } else {
        let sign = if exp < 0 { '-' } else { '+' };
        format!("{}e{sign}{:02}", strip_fraction_zeros(mantissa), exp.abs())
    }
}

/// Drops trailing zeros of a decimal fraction, and the point if nothing is left after it.
fn strip_fraction_zeros(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

/// Appends the decimal digits of an int8 (what `ostream << int` prints).
fn push_i8(out: &mut String, v: i8) {
    let mut n = i16::from(v);
    if n < 0 {
        out.push('-');
        n = -n;
    }
    let digit = |d: i16| char::from(b'0' + d as u8);
    if n >= 100 {
        out.push(digit(n / 100));
    }
    if n >= 10 {
        out.push(digit(n / 10 % 10));
    }
    out.push(digit(n % 10));
}

/// The whitespace-separated tokens of a line, borrowed.
fn tokens(line: &[u8]) -> impl Iterator<Item = &[u8]> {
    line.split(u8::is_ascii_whitespace)
        .filter(|t| !t.is_empty())
}

/// A line without its terminating `\n`.
fn strip_newline(piece: &[u8]) -> &[u8] {
    piece.strip_suffix(b"\n").unwrap_or(piece)
}

/// A token as text for an error message, cut to 40 bytes.
fn token_text(tok: &[u8]) -> String {
    String::from_utf8_lossy(&tok[..tok.len().min(40)]).into_owned()
}

/// Parses the bytes of a `.map` file; `source` names it in errors (a non-UTF-8 byte is
/// a bad value on its line).
pub fn parse_map_bytes(bytes: &[u8], source: &str) -> Result<OccupancyGrid, MapFileError> {
    let err = |line: usize, problem: MapProblem| MapFileError::Parse {
        file: source.to_string(),
        line,
        problem,
    };
    // Lines with their '\n'; `split_inclusive` yields no empty piece after the final
    // newline, so running out of lines means the text really ended.
    let mut pieces = bytes.split_inclusive(|&b| b == b'\n');
    let header = pieces.next().unwrap_or_default();
    let geometry = parse_header(strip_newline(header)).map_err(|p| err(1, p))?;
    let mut cells = Vec::with_capacity(geometry.len().min(bytes.len()));
    // Byte offset of the text after the current line, to tell a blank row from blank
    // lines at the end.
    let mut offset = header.len();
    for y in 0..geometry.height {
        let line_no = y + 2;
        let missing = MapProblem::MissingRows {
            expected: geometry.height,
            found: y,
        };
        let Some(piece) = pieces.next() else {
            return Err(err(line_no, missing));
        };
        offset += piece.len();
        let line = strip_newline(piece);
        if tokens(line).next().is_none() && bytes[offset..].iter().all(u8::is_ascii_whitespace) {
            return Err(err(line_no, missing));
        }
        parse_row(line, y, geometry.width, &mut cells).map_err(|p| err(line_no, p))?;
    }
    for (i, piece) in pieces.enumerate() {
        if let Some(tok) = tokens(strip_newline(piece)).next() {
            let problem = MapProblem::TrailingGarbage {
                text: token_text(tok),
            };
            return Err(err(geometry.height + 2 + i, problem));
        }
    }
    Ok(OccupancyGrid { geometry, cells })
}

fn parse_header(line: &[u8]) -> Result<GridGeometry, MapProblem> {
    let mut fields: [&[u8]; 5] = [&[]; 5];
    let mut found = 0;
    for tok in tokens(line) {
        if let Some(f) = fields.get_mut(found) {
            *f = tok;
        }
        found += 1;
    }
    match found {
        0 => return Err(MapProblem::MissingHeader),
        5 => {}
        _ => return Err(MapProblem::HeaderFieldCount { found }),
    }
    let bad = |i: usize, expected: &'static str| MapProblem::BadHeaderField {
        field: HEADER_FIELDS[i],
        text: token_text(fields[i]),
        expected,
    };
    let text = |i: usize| std::str::from_utf8(fields[i]).unwrap_or("");
    let finite = |i: usize| {
        text(i)
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| bad(i, "a finite number"))
    };
    let count = |i: usize| {
        text(i)
            .parse::<usize>()
            .ok()
            .filter(|&n| n > 0)
            .ok_or_else(|| bad(i, "a whole number of cells, at least 1"))
    };
    let (origin_x, origin_y) = (finite(0)?, finite(1)?);
    let (width, height) = (count(2)?, count(3)?);
    if width.checked_mul(height).is_none() {
        return Err(bad(3, "width * height to fit in memory"));
    }
    let meters_per_cell = finite(4)?;
    if meters_per_cell <= 0.0 {
        return Err(bad(4, "a positive number of metres"));
    }
    Ok(GridGeometry {
        origin_x,
        origin_y,
        width,
        height,
        meters_per_cell,
    })
}

fn parse_row(line: &[u8], row: usize, width: usize, cells: &mut Vec<i8>) -> Result<(), MapProblem> {
    let mut toks = tokens(line);
    for column in 0..width {
        let Some(tok) = toks.next() else {
            return Err(MapProblem::RowLength {
                row,
                expected: width,
                found: column,
            });
        };
        let text = || token_text(tok);
        cells.push(match parse_i8(tok) {
            Some(Ok(v)) => v,
            Some(Err(())) => {
                return Err(MapProblem::OutOfRange {
                    row,
                    column,
                    text: text(),
                });
            }
            None => {
                return Err(MapProblem::NotAnInteger {
                    row,
                    column,
                    text: text(),
                });
            }
        });
    }
    let extra = toks.count();
    if extra > 0 {
        return Err(MapProblem::RowLength {
            row,
            expected: width,
            found: width + extra,
        });
    }
    Ok(())
}

/// An optionally signed decimal integer: `None` when it is not one, `Some(Err)` when it
/// is one outside int8.
fn parse_i8(tok: &[u8]) -> Option<Result<i8, ()>> {
    let (negative, digits) = match tok {
        [b'-', rest @ ..] => (true, rest),
        [b'+', rest @ ..] => (false, rest),
        _ => (false, tok),
    };
    if digits.is_empty() || !digits.iter().all(u8::is_ascii_digit) {
        return None;
    }
    let mut magnitude: i16 = 0;
    for &d in digits {
        magnitude = magnitude * 10 + i16::from(d - b'0');
        // Stop before overflow: anything past 128 is out of range whatever follows.
        if magnitude > 128 {
            return Some(Err(()));
        }
    }
    let value = if negative { -magnitude } else { magnitude };
    Some(i8::try_from(value).map_err(|_| ()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn problem(text: &str) -> (usize, MapProblem) {
        match parse_map(text, "t.map") {
            Err(MapFileError::Parse {
                file,
                line,
                problem,
            }) => {
                assert_eq!(file, "t.map");
                (line, problem)
            }
            other => panic!("expected a parse error, got {other:?}"),
        }
    }

    #[test]
    fn parses_a_tiny_map() {
        let g = parse_map("-1.5 2 3 2 0.25\n0 -128 127 \n5 -5 1 \n", "t.map").unwrap();
        assert_eq!(
            g.geometry,
            GridGeometry {
                origin_x: -1.5,
                origin_y: 2.0,
                width: 3,
                height: 2,
                meters_per_cell: 0.25
            }
        );
        // Row y = 0 is the first row of the file.
        assert_eq!(g.cells, vec![0, -128, 127, 5, -5, 1]);
    }

    #[test]
    fn accepts_other_whitespace_and_trailing_blank_lines() {
        let g = parse_map("0 0 2 1 1\r\n+3\t-0\r\n\n  \n", "t.map").unwrap();
        assert_eq!(g.cells, vec![3, 0]);
        let g = parse_map("0 0 2 1 1\n1 2", "t.map").unwrap();
        assert_eq!(g.cells, vec![1, 2]);
    }

    #[test]
    fn writes_the_course_bytes() {
        let g = OccupancyGrid {
            geometry: GridGeometry {
                origin_x: -7.5,
                origin_y: -5.0,
                width: 3,
                height: 2,
                meters_per_cell: 0.05,
            },
            cells: vec![0, -128, 127, 5, -5, 10],
        };
        let text = format_map(&g);
        assert_eq!(text, "-7.5 -5 3 2 0.05\n0 -128 127 \n5 -5 10 \n");
        assert_eq!(parse_map(&text, "t.map").unwrap(), g);
    }

    #[test]
    fn cpp_double_formatting() {
        let cases = [
            (-5.0, "-5"),
            (-7.5, "-7.5"),
            (0.05, "0.05"),
            (0.0, "0"),
            (-0.0, "-0"),
            (100000.0, "100000"),
            (1e6, "1e+06"),
            (999999.5, "1e+06"),
            (1234567.0, "1.23457e+06"),
            (0.0001, "0.0001"),
            (0.00001, "1e-05"),
            (0.000123456, "0.000123456"),
            (1.0000005, "1"),
            (-1.23456789, "-1.23457"),
            (1e21, "1e+21"),
            (f64::INFINITY, "inf"),
        ];
        for (v, want) in cases {
            assert_eq!(format_cpp_double(v), want, "{v:e}");
        }
    }

    #[test]
    fn header_errors() {
        assert_eq!(problem(""), (1, MapProblem::MissingHeader));
        assert_eq!(problem("  \n0\n"), (1, MapProblem::MissingHeader));
        assert_eq!(
            problem("0 0 2 1\n"),
            (1, MapProblem::HeaderFieldCount { found: 4 })
        );
        let (line, p) = problem("0 x 2 1 0.05\n");
        assert_eq!(line, 1);
        assert_eq!(
            p,
            MapProblem::BadHeaderField {
                field: "origin_y",
                text: "x".into(),
                expected: "a finite number"
            }
        );
        assert!(matches!(
            problem("0 0 2.5 1 0.05\n").1,
            MapProblem::BadHeaderField { field: "width", .. }
        ));
        assert!(matches!(
            problem("0 0 2 0 0.05\n").1,
            MapProblem::BadHeaderField {
                field: "height",
                ..
            }
        ));
        assert!(matches!(
            problem("nan 0 2 1 0.05\n").1,
            MapProblem::BadHeaderField {
                field: "origin_x",
                ..
            }
        ));
        assert!(matches!(
            problem("0 0 2 1 -1\n").1,
            MapProblem::BadHeaderField {
                field: "meters_per_cell",
                ..
            }
        ));
        let huge = format!("0 0 {0} {0} 1\n", usize::MAX / 2);
        assert!(matches!(
            problem(&huge).1,
            MapProblem::BadHeaderField {
                field: "height",
                ..
            }
        ));
    }

    #[test]
    fn row_errors_name_line_row_and_column() {
        let head = "0 0 3 2 1\n";
        assert_eq!(
            problem(&format!("{head}1 2 3\n4 5\n")),
            (
                3,
                MapProblem::RowLength {
                    row: 1,
                    expected: 3,
                    found: 2
                }
            )
        );
        assert_eq!(
            problem(&format!("{head}1 2 3 4 5\n")),
            (
                2,
                MapProblem::RowLength {
                    row: 0,
                    expected: 3,
                    found: 5
                }
            )
        );
        assert_eq!(
            problem(&format!("{head}1 2 3\n4 1e2 6\n")),
            (
                3,
                MapProblem::NotAnInteger {
                    row: 1,
                    column: 1,
                    text: "1e2".into()
                }
            )
        );
        assert_eq!(
            problem(&format!("{head}1 2 -129\n")),
            (
                2,
                MapProblem::OutOfRange {
                    row: 0,
                    column: 2,
                    text: "-129".into()
                }
            )
        );
        assert_eq!(
            problem(&format!("{head}128 2 3\n")),
            (
                2,
                MapProblem::OutOfRange {
                    row: 0,
                    column: 0,
                    text: "128".into()
                }
            )
        );
        assert_eq!(
            problem(&format!("{head}99999999999999999999 2 3\n")).1,
            MapProblem::OutOfRange {
                row: 0,
                column: 0,
                text: "99999999999999999999".into()
            }
        );
        assert!(matches!(
            problem(&format!("{head}- 2 3\n")).1,
            MapProblem::NotAnInteger { .. }
        ));
    }

    #[test]
    fn missing_rows_and_trailing_garbage() {
        let head = "0 0 2 3 1\n";
        let missing = MapProblem::MissingRows {
            expected: 3,
            found: 1,
        };
        assert_eq!(problem(&format!("{head}1 2\n")), (3, missing.clone()));
        assert_eq!(problem(&format!("{head}1 2\n\n\n")), (3, missing));
        // A blank line inside the rows is a short row, not the end.
        assert_eq!(
            problem(&format!("{head}1 2\n\n3 4\n")),
            (
                3,
                MapProblem::RowLength {
                    row: 1,
                    expected: 2,
                    found: 0
                }
            )
        );
        assert_eq!(
            problem(&format!("{head}1 2\n3 4\n5 6\n\n7 8\n")),
            (6, MapProblem::TrailingGarbage { text: "7".into() })
        );
    }

    #[test]
    fn error_message_names_file_and_line() {
        let e = parse_map("0 0 2 1 1\n1 2 3\n", "arena.map").unwrap_err();
        assert_eq!(
            e.to_string(),
            "arena.map:2: row y=0 has 3 values, expected 2 (the header's width)"
        );
    }
}

//! Readers for the Moving AI grid path-finding benchmark (Sturtevant, "Benchmarks for
//! Grid-Based Pathfinding", IEEE TCIAIG 2012, <https://movingai.com/benchmarks/formats.html>),
//! used to check that A* with the wall cost off returns exactly optimal lengths.
//!
//! `.map`: `type octile`, `height H`, `width W`, `map`, then H rows of W characters;
//! `.` and `G` are passable, everything else is blocked; x is the column, y the row.
//! `.scen`: `version 1`, then one problem a line, either in the original tab-separated
//! format `bucket map width height start_x start_y goal_x goal_y optimal_length` or in the
//! reduced format `start_row start_col goal_row goal_col optimal_length` (rows first!).
//! The format is told by the field count of the first problem and must not change.
//! Errors name the file and the 1-based line.

use std::path::{Path, PathBuf};

use crate::mapping::Cell;
use crate::planning::passability::PassabilityGrid;

/// Why a benchmark file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum MovingAiError {
    /// The file could not be read.
    #[error("{}: {err}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        err: std::io::Error,
    },
    /// The text is malformed.
    #[error("{file}:{line}: {problem}")]
    Parse {
        /// The file name given to the parser.
        file: String,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        problem: String,
    },
}

/// A benchmark map.
#[derive(Clone, Debug, PartialEq)]
pub struct MovingAiMap {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Row-major passability, index `y * width + x`.
    pub passable: Vec<bool>,
}

impl MovingAiMap {
    /// The map as the search core's input (no entry costs).
    pub fn passability(&self) -> PassabilityGrid {
        PassabilityGrid::from_mask(self.width, self.height, self.passable.clone())
    }
}

/// One benchmark problem.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Problem {
    /// Start cell (x = column, y = row).
    pub start: Cell,
    /// Goal cell.
    pub goal: Cell,
    /// Length of an optimal 8-connected path without corner cutting (straight 1,
    /// diagonal sqrt2).
    pub optimal_length: f64,
    /// The map's (width, height) as the original format states it; `None` in the reduced.
    pub map_size: Option<(usize, usize)>,
}

/// Builds parse errors for one file.
fn error_in(file: &str) -> impl Fn(usize, String) -> MovingAiError + '_ {
    move |line, problem| MovingAiError::Parse {
        file: file.into(),
        line,
        problem,
    }
}

fn read_text(path: &Path) -> Result<String, MovingAiError> {
    crate::core::text_file::read_to_string(path).map_err(|err| MovingAiError::Io {
        path: path.to_path_buf(),
        err,
    })
}

/// Parses a `.map`; `file` names it in errors.
///
/// # Errors
/// [`MovingAiError::Parse`] naming the first bad line.
pub fn parse_map(text: &str, file: &str) -> Result<MovingAiMap, MovingAiError> {
    let err = error_in(file);
    let mut lines = text
        .lines()
        .map(|l| l.trim_end_matches('\r'))
        .enumerate()
        .map(|(i, l)| (i + 1, l));
    let mut header = |want: &str| -> Result<(usize, String), MovingAiError> {
        let (n, l) = lines
            .next()
            .ok_or_else(|| err(0, format!("missing `{want}` line")))?;
        match l.split_once(' ') {
            Some((key, value)) if key == want => Ok((n, value.trim().to_string())),
            _ => Err(err(n, format!("expected `{want} ...`, found `{l}`"))),
        }
    };
    let (n, kind) = header("type")?;
    if kind != "octile" {
        return Err(err(n, format!("map type `{kind}` is not octile")));
    }
    let mut size = |key| -> Result<usize, MovingAiError> {
        let (n, v) = header(key)?;
        v.parse()
            .map_err(|_| err(n, format!("{key} `{v}` is not a number")))
    };
    let (height, width) = (size("height")?, size("width")?);
    match lines.next() {
        Some((_, "map")) => {}
        Some((n, l)) => return Err(err(n, format!("expected `map`, found `{l}`"))),
        None => return Err(err(4, "missing `map` line".into())),
    }
    // The header's sizes are not trusted for the allocation: the rows must be in the
    // text, so it bounds how many cells there can be.
    if width.checked_mul(height).is_none_or(|n| n > text.len()) {
        // The header is read line by line from the top: `width` is line 3.
        let problem = format!(
            "height {height} x width {width} cells cannot fit in a {} byte file",
            text.len()
        );
        return Err(err(3, problem));
    }
    let mut passable = Vec::with_capacity(width * height);
    for y in 0..height {
        let (n, row) = lines
            .next()
            .ok_or_else(|| err(5 + y, format!("missing row {y} of {height}")))?;
        if row.len() != width {
            return Err(err(
                n,
                format!("row {y} has {} characters, expected {width}", row.len()),
            ));
        }
        passable.extend(row.bytes().map(|b| b == b'.' || b == b'G'));
    }
    if let Some((n, _)) = lines.find(|(_, l)| !l.trim().is_empty()) {
        return Err(err(n, format!("text after the {height} rows")));
    }
    Ok(MovingAiMap {
        width,
        height,
        passable,
    })
}

/// Parses a `.scen` in either format; `file` names it in errors.
///
/// # Errors
/// [`MovingAiError::Parse`] naming the first bad line.
pub fn parse_scen(text: &str, file: &str) -> Result<Vec<Problem>, MovingAiError> {
    let err = error_in(file);
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l))
        .filter(|(_, l)| !l.trim().is_empty());
    match lines.next() {
        Some((_, l)) if l.starts_with("version") => {}
        Some((n, l)) => return Err(err(n, format!("expected `version ...`, found `{l}`"))),
        None => return Err(err(1, "missing `version` line".into())),
    }
    let mut fields_per_line = None;
    let mut out = Vec::new();
    for (n, l) in lines {
        let f: Vec<&str> = l.split_whitespace().collect();
        let expected = *fields_per_line.get_or_insert(f.len());
        if f.len() != expected || !(expected == 9 || expected == 5) {
            let problem = format!(
                "{} fields; expected 9 (original format) or 5 (reduced), as the first problem",
                f.len()
            );
            return Err(err(n, problem));
        }
        let int = |i: usize| {
            f[i].parse::<i32>()
                .map_err(|_| err(n, format!("field {} `{}` is not an integer", i + 1, f[i])))
        };
        let optimal_length: f64 = f[expected - 1].parse().map_err(|_| {
            err(
                n,
                format!("optimal length `{}` is not a number", f[expected - 1]),
            )
        })?;
        let problem = if expected == 9 {
            let size = |i: usize| {
                int(i).and_then(|v| {
                    usize::try_from(v).map_err(|_| err(n, "negative map size".into()))
                })
            };
            Problem {
                start: Cell::new(int(4)?, int(5)?),
                goal: Cell::new(int(6)?, int(7)?),
                optimal_length,
                map_size: Some((size(2)?, size(3)?)),
            }
        } else {
            // Rows first: (row, col) = (y, x).
            Problem {
                start: Cell::new(int(1)?, int(0)?),
                goal: Cell::new(int(3)?, int(2)?),
                optimal_length,
                map_size: None,
            }
        };
        out.push(problem);
    }
    Ok(out)
}

/// Reads and parses a `.map` file.
///
/// # Errors
/// See [`parse_map`]; [`MovingAiError::Io`] when unreadable.
pub fn read_map(path: &Path) -> Result<MovingAiMap, MovingAiError> {
    parse_map(&read_text(path)?, &path.display().to_string())
}

/// Reads and parses a `.scen` file.
///
/// # Errors
/// See [`parse_scen`]; [`MovingAiError::Io`] when unreadable.
pub fn read_scen(path: &Path) -> Result<Vec<Problem>, MovingAiError> {
    parse_scen(&read_text(path)?, &path.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::grid_search::GridSearch;

    const MAP: &str = "type octile\nheight 3\nwidth 4\nmap\n.G@.\n..T.\n....\n";

    #[test]
    fn map_rows_and_passability() {
        let m = parse_map(MAP, "t.map").unwrap();
        assert_eq!((m.width, m.height), (4, 3));
        let want = [
            true, true, false, true, true, true, false, true, true, true, true, true,
        ];
        assert_eq!(m.passable, want);
        // (0, 0) -> (3, 0) passes column 2 at row 2; the block at (2, 1) forbids the
        // diagonals next to it: one diagonal and five straight steps.
        let p = GridSearch::new()
            .search(&m.passability(), Cell::new(0, 0), Cell::new(3, 0))
            .unwrap();
        assert_eq!(p.length_cells(), 5.0 + std::f64::consts::SQRT_2);
    }

    #[test]
    fn map_errors_name_the_line() {
        let e = parse_map(
            "type octile\nheight 3\nwidth 4\nmap\n.G@.\n..T\n....\n",
            "t.map",
        )
        .unwrap_err();
        assert_eq!(e.to_string(), "t.map:6: row 1 has 3 characters, expected 4");
        let e = parse_map("type octile\nwidth 4\n", "t.map").unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.map:2: expected `height ...`, found `width 4`"
        );
        assert!(
            parse_map(&format!("{MAP}.\n"), "t.map")
                .unwrap_err()
                .to_string()
                .starts_with("t.map:8:")
        );
    }

    #[test]
    fn header_sizes_beyond_the_text_are_refused_before_allocating() {
        // Seen while writing the fuzz targets: the product overflowed, or asked for
        // terabytes, before a single row was read.
        for (h, w) in [("18446744073709551615", "2"), ("4000000", "4000000")] {
            let text = format!("type octile\nheight {h}\nwidth {w}\nmap\n....\n");
            let e = parse_map(&text, "big.map").unwrap_err().to_string();
            assert!(e.starts_with("big.map:3: height"), "{e}");
        }
    }

    #[test]
    fn both_scen_formats() {
        let orig = parse_scen(
            "version 1\n0\tarena.map\t49\t49\t19\t26\t19\t29\t3.00000000\n",
            "a.scen",
        )
        .unwrap();
        let want = Problem {
            start: Cell::new(19, 26),
            goal: Cell::new(19, 29),
            optimal_length: 3.0,
            map_size: Some((49, 49)),
        };
        assert_eq!(orig, vec![want]);
        // Reduced: rows first.
        let red = parse_scen(
            "version 1\n17 85 29 101 20.97056274\n108 252 86 252 22.0\n",
            "b.scen",
        )
        .unwrap();
        assert_eq!(red[0].start, Cell::new(85, 17));
        assert_eq!(red[0].goal, Cell::new(101, 29));
        assert_eq!(red[1].optimal_length, 22.0);
        let e = parse_scen("version 1\n1 2 3 4 5\n1 2 3 4\n", "b.scen").unwrap_err();
        assert!(e.to_string().starts_with("b.scen:3: 4 fields"), "{e}");
        let e = parse_scen("version 1\n1 2 x 4 5\n", "b.scen").unwrap_err();
        assert_eq!(e.to_string(), "b.scen:2: field 3 `x` is not an integer");
        assert!(parse_scen("1 2 3 4 5\n", "b.scen").is_err());
    }
}

//! ROS `map_server` maps: an 8-bit grey PGM image and the YAML file that places it.
//!
//! Formats: the map_server YAML of <http://wiki.ros.org/map_server#YAML_format>
//! (`image`, `resolution`, `origin: [x, y, yaw]`, `negate`, `occupied_thresh`,
//! `free_thresh`, `mode`) and netpbm PGM, <https://netpbm.sourceforge.net/doc/pgm.html>
//! (`P5` binary or `P2` ASCII; header `magic width height maxval`, `#` comments allowed
//! between header tokens; rows top first, so the first image row is grid row
//! `height - 1`).
//!
//! Writing is trinary: unknown (log odds 0) is 205, occupied (> 0) is 0 (black), free
//! (< 0) is 254. With map_server's reading `p = (255 - pixel) / 255`, 205 gives
//! p = 0.196..., which lies between the written thresholds 0.196 and 0.65, so it reads
//! back as unknown. Reading applies the YAML's `negate` and thresholds the same way as
//! map_server (p > occupied_thresh is occupied, p < free_thresh free, else unknown) and
//! stores [`OCCUPIED_LOG_ODDS`], [`FREE_LOG_ODDS`] or 0. `mode: scale` is read like
//! trinary (its in-between shades become unknown); `mode: raw` is refused.
//!
//! The YAML reader handles the flat `key: value` files map_server writes, not YAML in
//! general (no block sequences, no nesting); unknown keys are ignored.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use super::grid::{GridGeometry, OccupancyGrid};
use super::log_odds::{is_free, is_occupied};

/// Log odds given to a pixel that reads as occupied.
pub const OCCUPIED_LOG_ODDS: i8 = 100;
/// Log odds given to a pixel that reads as free.
pub const FREE_LOG_ODDS: i8 = -100;

/// Pixel written for an occupied cell.
const PIXEL_OCCUPIED: u8 = 0;
/// Pixel written for a free cell.
const PIXEL_FREE: u8 = 254;
/// Pixel written for an unknown cell (map_server's own unknown shade).
const PIXEL_UNKNOWN: u8 = 205;
/// `occupied_thresh` written to the YAML (map_server's customary value).
const WRITTEN_OCCUPIED_THRESH: f64 = 0.65;
/// `free_thresh` written to the YAML: just below 205's p = 50/255 = 0.19607.
const WRITTEN_FREE_THRESH: f64 = 0.196;

/// Why a ROS map could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum RosMapError {
    /// A file could not be read or written.
    #[error("{}: {err}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        err: io::Error,
    },
    /// A YAML line holds a bad value.
    #[error("{}:{line}: {field}: {problem}", file.display())]
    Yaml {
        /// The YAML file.
        file: PathBuf,
        /// The 1-based line.
        line: usize,
        /// The key (or the line's text when it has no key).
        field: String,
        /// What is wrong.
        problem: String,
    },
    /// A required YAML key is absent.
    #[error("{}: missing field `{field}`", file.display())]
    MissingField {
        /// The YAML file.
        file: PathBuf,
        /// The key.
        field: &'static str,
    },
    /// The PGM image is malformed.
    #[error("{}: {problem}", file.display())]
    Pgm {
        /// The image file.
        file: PathBuf,
        /// What is wrong.
        problem: String,
    },
}

/// Writes a grid as a map_server map: a binary PGM at `pgm_path` and its YAML at
/// `yaml_path`.
///
/// The YAML's `image` is the PGM's file name when both files share a folder (map_server
/// resolves it against the YAML's folder), else the PGM's absolute path.
pub fn write_pgm_yaml(
    grid: &OccupancyGrid,
    pgm_path: &Path,
    yaml_path: &Path,
) -> Result<(), RosMapError> {
    let folder = |p: &Path| match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let image = match pgm_path.file_name() {
        Some(name) if folder(pgm_path) == folder(yaml_path) => PathBuf::from(name),
        _ => std::path::absolute(pgm_path).map_err(io_error(pgm_path))?,
    };
    fs::write(pgm_path, encode_pgm(grid)).map_err(io_error(pgm_path))?;
    let yaml = yaml_text(&grid.geometry, &image.to_string_lossy());
    fs::write(yaml_path, yaml).map_err(io_error(yaml_path))
}

/// Reads a map_server map: the YAML at `yaml_path` and the PGM it names.
pub fn read_pgm_yaml(yaml_path: &Path) -> Result<OccupancyGrid, RosMapError> {
    let text = crate::core::text_file::read_to_string(yaml_path).map_err(io_error(yaml_path))?;
    let meta = parse_yaml(&text, yaml_path)?;
    let pgm_path = yaml_path
        .parent()
        .unwrap_or(Path::new(""))
        .join(&meta.image);
    let bytes = fs::read(&pgm_path).map_err(io_error(&pgm_path))?;
    let pgm = parse_pgm(&bytes).map_err(|problem| RosMapError::Pgm {
        file: pgm_path.clone(),
        problem,
    })?;
    Ok(grid_from_pgm(&pgm, &meta))
}

/// Parses a map_server map held in memory: the YAML's text and the bytes of the PGM it
/// names (`yaml_file` and `pgm_file` name them in errors; the YAML's `image` is not
/// opened).
pub fn parse_pgm_yaml(
    yaml_text: &str,
    yaml_file: &Path,
    pgm_bytes: &[u8],
    pgm_file: &Path,
) -> Result<OccupancyGrid, RosMapError> {
    let meta = parse_yaml(yaml_text, yaml_file)?;
    let pgm = parse_pgm(pgm_bytes).map_err(|problem| RosMapError::Pgm {
        file: pgm_file.to_path_buf(),
        problem,
    })?;
    Ok(grid_from_pgm(&pgm, &meta))
}

/// Wraps an I/O error with the file it concerns.
fn io_error(path: &Path) -> impl FnOnce(io::Error) -> RosMapError + '_ {
    move |err| RosMapError::Io {
        path: path.to_path_buf(),
        err,
    }
}

/// The binary PGM of a grid, top row first.
pub fn encode_pgm(grid: &OccupancyGrid) -> Vec<u8> {
    let g = &grid.geometry;
    let mut out = format!("P5\n{} {}\n255\n", g.width, g.height).into_bytes();
    out.reserve(grid.cells.len());
    if g.width > 0 {
        for row in grid.cells.chunks(g.width).rev() {
            out.extend(row.iter().map(|&l| match l {
                l if is_occupied(l) => PIXEL_OCCUPIED,
                l if is_free(l) => PIXEL_FREE,
                _ => PIXEL_UNKNOWN,
            }));
        }
    }
    out
}

/// The YAML describing a PGM of a grid of geometry `g`, named `image` (relative to the
/// YAML's folder, or absolute).
pub fn yaml_text(g: &GridGeometry, image: &str) -> String {
    // `{:?}` keeps a decimal point on whole numbers (`-5.0`), so YAML reads floats.
    format!(
        "image: {image}\nresolution: {:?}\norigin: [{:?}, {:?}, 0.0]\nnegate: 0\n\
         occupied_thresh: {WRITTEN_OCCUPIED_THRESH:?}\nfree_thresh: {WRITTEN_FREE_THRESH:?}\n\
         mode: trinary\n",
        g.meters_per_cell, g.origin_x, g.origin_y
    )
}

/// What a map YAML says.
#[derive(Clone, Debug, PartialEq)]
struct MapYaml {
    image: String,
    resolution: f64,
    origin: (f64, f64),
    negate: bool,
    occupied_thresh: f64,
    free_thresh: f64,
}

/// Parses a flat map_server YAML; `file` names it in errors.
fn parse_yaml(text: &str, file: &Path) -> Result<MapYaml, RosMapError> {
    let bad = |line: usize, field: &str, problem: String| RosMapError::Yaml {
        file: file.to_path_buf(),
        line,
        field: field.to_string(),
        problem,
    };
    let (mut image, mut resolution, mut origin) = (None, None, None);
    let (mut negate, mut occupied, mut free) = (None, None, None);
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = strip_comment(raw).trim();
        if line.is_empty() || line == "---" || line == "..." {
            continue;
        }
        let Some((key, value)) = line.split_once(':') else {
            return Err(bad(line_no, line, "expected `key: value`".to_string()));
        };
        let (key, value) = (key.trim(), unquote(value.trim()));
        let number = || {
            value
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(line_no, key, format!("`{value}` is not a number")))
        };
        let fraction = || {
            number().and_then(|v| match (0.0..=1.0).contains(&v) {
                true => Ok(v),
                false => Err(bad(line_no, key, format!("{v} is not within 0..=1"))),
            })
        };
        let slot = match key {
            "image" if !value.is_empty() => set(&mut image, value.to_string()),
            "image" => return Err(bad(line_no, key, "empty file name".to_string())),
            "resolution" => match number()? {
                r if r > 0.0 => set(&mut resolution, r),
                r => return Err(bad(line_no, key, format!("{r} is not positive"))),
            },
            "origin" => {
                let o = parse_origin(value).map_err(|p| bad(line_no, key, p))?;
                set(&mut origin, o)
            }
            "negate" => match value {
                "0" | "false" => set(&mut negate, false),
                "1" | "true" => set(&mut negate, true),
                _ => return Err(bad(line_no, key, format!("`{value}` is not 0 or 1"))),
            },
            "occupied_thresh" => set(&mut occupied, (line_no, fraction()?)),
            "free_thresh" => set(&mut free, (line_no, fraction()?)),
            "mode" => match value {
                "trinary" | "scale" => true,
                _ => {
                    let problem = format!("`{value}` is not supported (trinary or scale)");
                    return Err(bad(line_no, key, problem));
                }
            },
            _ => true,
        };
        if !slot {
            return Err(bad(line_no, key, "given twice".to_string()));
        }
    }
    let missing = |field| RosMapError::MissingField {
        file: file.to_path_buf(),
        field,
    };
    let (occ_line, occupied_thresh) = occupied.ok_or_else(|| missing("occupied_thresh"))?;
    let (free_line, free_thresh) = free.ok_or_else(|| missing("free_thresh"))?;
    if free_thresh > occupied_thresh {
        let problem =
            format!("{free_thresh} exceeds occupied_thresh {occupied_thresh} (line {occ_line})");
        return Err(bad(free_line, "free_thresh", problem));
    }
    Ok(MapYaml {
        image: image.ok_or_else(|| missing("image"))?,
        resolution: resolution.ok_or_else(|| missing("resolution"))?,
        origin: origin.ok_or_else(|| missing("origin"))?,
        negate: negate.unwrap_or(false),
        occupied_thresh,
        free_thresh,
    })
}

/// Fills an empty slot; false when it was already filled (a repeated key).
fn set<T>(slot: &mut Option<T>, value: T) -> bool {
    slot.replace(value).is_none()
}

/// The line without a YAML comment (`#` at the start or after whitespace).
fn strip_comment(line: &str) -> &str {
    let bytes = line.as_bytes();
    let at = (0..bytes.len())
        .find(|&i| bytes[i] == b'#' && (i == 0 || bytes[i - 1].is_ascii_whitespace()));
    at.map_or(line, |i| &line[..i])
}

/// A scalar without its surrounding quotes, if it has them.
fn unquote(value: &str) -> &str {
    for q in ['"', '\''] {
        if let Some(inner) = value.strip_prefix(q).and_then(|v| v.strip_suffix(q)) {
            return inner;
        }
    }
    value
}

/// `[x, y, yaw]` with yaw 0 (the grid has no rotation).
fn parse_origin(value: &str) -> Result<(f64, f64), String> {
    let inner = value
        .strip_prefix('[')
        .and_then(|v| v.strip_suffix(']'))
        .ok_or_else(|| format!("`{value}` is not a flow list `[x, y, yaw]`"))?;
    let mut xyz = [0.0; 3];
    let parts: Vec<&str> = inner.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!(
            "`{value}` has {} entries, expected 3 (x, y, yaw)",
            parts.len()
        ));
    }
    for (v, part) in xyz.iter_mut().zip(&parts) {
        *v = part
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("`{part}` is not a number"))?;
    }
    if xyz[2] != 0.0 {
        return Err(format!(
            "yaw {} is not supported (the grid is axis-aligned)",
            xyz[2]
        ));
    }
    Ok((xyz[0], xyz[1]))
}

/// A decoded PGM: samples row-major, top row first.
#[derive(Clone, Debug, PartialEq)]
struct Pgm {
    width: usize,
    height: usize,
    maxval: u16,
    samples: Vec<u16>,
}

/// A read position in the PGM bytes.
struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Cursor<'a> {
    /// Skips whitespace and `#` comments (to the end of their line).
    fn skip_blanks(&mut self) {
        while let Some(&b) = self.bytes.get(self.pos) {
            if b == b'#' {
                while self.bytes.get(self.pos).is_some_and(|&b| b != b'\n') {
                    self.pos += 1;
                }
            } else if b.is_ascii_whitespace() {
                self.pos += 1;
            } else {
                break;
            }
        }
    }

    /// The next whitespace-delimited token (empty at the end of the bytes).
    fn token(&mut self) -> &'a [u8] {
        self.skip_blanks();
        let start = self.pos;
        while self
            .bytes
            .get(self.pos)
            .is_some_and(|&b| !b.is_ascii_whitespace() && b != b'#')
        {
            self.pos += 1;
        }
        &self.bytes[start..self.pos]
    }

    /// The next token as a decimal number no larger than `max`.
    fn number(&mut self, what: &str, max: usize) -> Result<usize, String> {
        let tok = self.token();
        let text = String::from_utf8_lossy(tok);
        match text.parse::<usize>() {
            Ok(n) if n <= max => Ok(n),
            Ok(n) => Err(format!("{what} {n} exceeds {max}")),
            Err(_) if tok.is_empty() => Err(format!("file ends before the {what}")),
            Err(_) => Err(format!("{what} `{text}` is not a whole number")),
        }
    }
}

/// Decodes a `P5` or `P2` PGM.
fn parse_pgm(bytes: &[u8]) -> Result<Pgm, String> {
    let mut cur = Cursor { bytes, pos: 0 };
    let binary = match cur.token() {
        b"P5" => true,
        b"P2" => false,
        m => {
            return Err(format!(
                "magic `{}` is not P5 or P2",
                String::from_utf8_lossy(m)
            ));
        }
    };
    let width = cur.number("width", u32::MAX as usize)?;
    let height = cur.number("height", u32::MAX as usize)?;
    let maxval = cur.number("maxval", u16::MAX as usize)? as u16;
    if width == 0 || height == 0 || maxval == 0 {
        return Err(format!("size {width}x{height} or maxval {maxval} is zero"));
    }
    let n = width
        .checked_mul(height)
        .ok_or_else(|| format!("size {width}x{height} is too large"))?;
    // Allocate no more than the file could hold, whatever its header claims.
    let mut samples = Vec::with_capacity(n.min(bytes.len()));
    if binary {
        // Exactly one whitespace byte separates maxval from the raster.
        let start = cur.pos + 1;
        let size = if maxval > 255 { 2 } else { 1 };
        let raster = bytes.get(start..).unwrap_or_default();
        if raster.len() / size < n {
            return Err(format!(
                "raster ends after {} of {n} pixels",
                raster.len() / size
            ));
        }
        samples.extend(raster.chunks_exact(size).take(n).map(|c| match c {
            [hi, lo] => u16::from_be_bytes([*hi, *lo]),
            _ => u16::from(c[0]),
        }));
    } else {
        for i in 0..n {
            samples.push(
                cur.number("pixel", u16::MAX as usize)
                    .map_err(|e| format!("{e} (pixel {i} of {n})"))? as u16,
            );
        }
    }
    if let Some(i) = samples.iter().position(|&s| s > maxval) {
        let (x, row) = (i % width, i / width);
        return Err(format!(
            "pixel (column {x}, row {row}) is {}, above maxval {maxval}",
            samples[i]
        ));
    }
    Ok(Pgm {
        width,
        height,
        maxval,
        samples,
    })
}

/// The grid of a PGM placed and thresholded by its YAML.
fn grid_from_pgm(pgm: &Pgm, meta: &MapYaml) -> OccupancyGrid {
    let geometry = GridGeometry {
        origin_x: meta.origin.0,
        origin_y: meta.origin.1,
        width: pgm.width,
        height: pgm.height,
        meters_per_cell: meta.resolution,
    };
    let max = f64::from(pgm.maxval);
    let classify = |s: u16| {
        // map_server: p = (255 - pixel) / 255, or pixel / 255 when negated.
        let s = f64::from(s);
        let p = if meta.negate {
            s / max
        } else {
            (max - s) / max
        };
        if p > meta.occupied_thresh {
            OCCUPIED_LOG_ODDS
        } else if p < meta.free_thresh {
            FREE_LOG_ODDS
        } else {
            0
        }
    };
    // Image rows are top first; grid row y = 0 is the bottom one.
    let cells = pgm
        .samples
        .chunks(pgm.width)
        .rev()
        .flatten()
        .map(|&s| classify(s))
        .collect();
    OccupancyGrid { geometry, cells }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> OccupancyGrid {
        OccupancyGrid {
            geometry: GridGeometry {
                origin_x: -5.0,
                origin_y: 2.5,
                width: 3,
                height: 2,
                meters_per_cell: 0.05,
            },
            // Row y = 0, then row y = 1.
            cells: vec![-5, 0, 7, 0, -128, 127],
        }
    }

    fn yaml(text: &str) -> Result<MapYaml, RosMapError> {
        parse_yaml(text, Path::new("m.yaml"))
    }

    const YAML: &str = "image: m.pgm\nresolution: 0.05\norigin: [-5.0, 2.5, 0.0]\nnegate: 0\n\
                        occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n";

    #[test]
    fn pgm_bytes_are_top_row_first_and_trinary() {
        let mut want = b"P5\n3 2\n255\n".to_vec();
        want.extend([205, 254, 0, 254, 205, 0]);
        assert_eq!(encode_pgm(&grid()), want);
        assert_eq!(yaml_text(&grid().geometry, "m.pgm"), YAML);
    }

    #[test]
    fn round_trip_through_files() {
        let dir = std::env::temp_dir().join(format!("botlab-ros-map-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let (pgm, yml) = (dir.join("m.pgm"), dir.join("m.yaml"));
        write_pgm_yaml(&grid(), &pgm, &yml).unwrap();
        assert_eq!(fs::read_to_string(&yml).unwrap(), YAML);
        let back = read_pgm_yaml(&yml).unwrap();
        fs::remove_dir_all(&dir).unwrap();
        assert_eq!(back.geometry, grid().geometry);
        assert_eq!(back.cells, vec![-100, 0, 100, 0, -100, 100]);
    }

    #[test]
    fn ascii_pgm_with_comments_negate_and_thresholds() {
        // maxval 100: p = (100 - s) / 100. Row 0 (top) becomes grid row y = 1.
        let pgm = parse_pgm(b"P2\n# made by hand\n3 # width\n2\n100\n0 35 36\n# mid\n80 81 100\n")
            .unwrap();
        assert_eq!(pgm.samples, vec![0, 35, 36, 80, 81, 100]);
        let meta = yaml(YAML).unwrap();
        let g = grid_from_pgm(&pgm, &meta);
        // p, top row: 1.0 occupied, 0.65 (not > 0.65) and 0.64 unknown;
        // bottom row: 0.20 unknown, 0.19 and 0 free.
        assert_eq!(g.cells, vec![0, -100, -100, 100, 0, 0]);
        let negated = MapYaml {
            negate: true,
            ..meta
        };
        // p is now s / 100: top row 0 free, 0.35 and 0.36 unknown; bottom row all occupied.
        assert_eq!(
            grid_from_pgm(&pgm, &negated).cells,
            vec![100, 100, 100, -100, 0, 0]
        );
    }

    #[test]
    fn binary_sixteen_bit_pgm() {
        let pgm = parse_pgm(b"P5 2 1 65535\n\x00\x01\xff\xff").unwrap();
        assert_eq!(
            (pgm.width, pgm.height, pgm.maxval, pgm.samples),
            (2, 1, 65535, vec![1, 65535])
        );
    }

    #[test]
    fn pgm_errors() {
        assert_eq!(
            parse_pgm(b"P6 1 1 255\n\0").unwrap_err(),
            "magic `P6` is not P5 or P2"
        );
        assert_eq!(
            parse_pgm(b"P5 2 2 255\n\0\0\0").unwrap_err(),
            "raster ends after 3 of 4 pixels"
        );
        assert_eq!(
            parse_pgm(b"P5 2 2").unwrap_err(),
            "file ends before the maxval"
        );
        assert_eq!(
            parse_pgm(b"P2 2 x 255").unwrap_err(),
            "height `x` is not a whole number"
        );
        assert_eq!(
            parse_pgm(b"P2 2 1 10 3 11").unwrap_err(),
            "pixel (column 1, row 0) is 11, above maxval 10"
        );
        assert_eq!(
            parse_pgm(b"P2 2 1 10 3").unwrap_err(),
            "file ends before the pixel (pixel 1 of 2)"
        );
    }

    #[test]
    fn yaml_comments_quotes_and_defaults() {
        let m = yaml(
            "# map\nimage: \"a b.pgm\" # the image\nresolution: 0.1\norigin: [1, -2, 0]\n\
                      occupied_thresh: 0.7\nfree_thresh: 0.2\nextra: ignored\n",
        )
        .unwrap();
        let want = MapYaml {
            image: "a b.pgm".into(),
            resolution: 0.1,
            origin: (1.0, -2.0),
            negate: false,
            occupied_thresh: 0.7,
            free_thresh: 0.2,
        };
        assert_eq!(m, want);
    }

    #[test]
    fn yaml_errors_name_file_line_and_field() {
        let cases = [
            (
                YAML.replace("[-5.0, 2.5, 0.0]", "[1, 2]"),
                "m.yaml:3: origin: `[1, 2]` has 2 entries, expected 3 (x, y, yaw)",
            ),
            (
                YAML.replace("[-5.0, 2.5, 0.0]", "[1, 2, 0.5]"),
                "m.yaml:3: origin: yaw 0.5 is not supported (the grid is axis-aligned)",
            ),
            (
                YAML.replace("0.05", "-1"),
                "m.yaml:2: resolution: -1 is not positive",
            ),
            (
                YAML.replace("negate: 0", "negate: 2"),
                "m.yaml:4: negate: `2` is not 0 or 1",
            ),
            (
                YAML.replace("trinary", "raw"),
                "m.yaml:7: mode: `raw` is not supported (trinary or scale)",
            ),
            (
                YAML.replace("0.196", "1.5"),
                "m.yaml:6: free_thresh: 1.5 is not within 0..=1",
            ),
            (
                YAML.replace("0.196", "0.9"),
                "m.yaml:6: free_thresh: 0.9 exceeds occupied_thresh 0.65 (line 5)",
            ),
            (
                YAML.replace("image: m.pgm\n", ""),
                "m.yaml: missing field `image`",
            ),
            (
                format!("{YAML}  - 3\n"),
                "m.yaml:8: - 3: expected `key: value`",
            ),
            (
                format!("{YAML}resolution: 1\n"),
                "m.yaml:8: resolution: given twice",
            ),
        ];
        for (text, want) in cases {
            assert_eq!(yaml(&text).unwrap_err().to_string(), want);
        }
    }

    #[test]
    fn missing_image_names_the_image_path() {
        let dir =
            std::env::temp_dir().join(format!("botlab-ros-map-missing-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let yml = dir.join("m.yaml");
        fs::write(&yml, YAML).unwrap();
        let e = read_pgm_yaml(&yml).unwrap_err();
        fs::remove_dir_all(&dir).unwrap();
        assert!(
            matches!(&e, RosMapError::Io { path, .. } if *path == dir.join("m.pgm")),
            "{e}"
        );
    }
}

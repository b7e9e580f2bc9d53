//! The map picture, like the course viewer (botgui): the occupancy grid in grey levels
//! with pose tracks, particles, frontier cells and poses drawn over it, saved as PNG.
//!
//! Each cell is a `pixels_per_cell` square; y points up (the top image row is the top
//! grid row, y = height - 1). A cell's grey level is `128 - log_odds` clamped to 0..=255
//! ([`cell_shade`]): unknown (0) is mid grey 128, free cells lighten toward white
//! (-127 gives 255), occupied ones darken toward black (127 gives 1), in proportion to
//! the log odds.
//!
//! There is no font, so no legend: the colour constants below are the palette, chosen
//! distinct from one another and from the greys, and equal to botgui's where it had one
//! (ODOMETRY red, TRUE_POSE orange, SLAM_POSE purple, path green).
//!
//! Drawing works on the pixel lattice as a [`GridGeometry`] with the grid's origin and
//! `meters_per_cell / pixels_per_cell`: world points become pixels through its
//! `cell_of`, and lines through the pixels are Bresenham's ([`walk_line`]), after
//! clipping to the image so that a pose far off the map costs nothing. The PNG (8-bit
//! RGB) is written with the `png` crate.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use crate::geometry::Pose2;
use crate::mapping::bresenham::walk_line;
use crate::mapping::grid::{Cell, GridGeometry, OccupancyGrid};

/// Pixels per cell side used when the caller has no preference.
pub const DEFAULT_PIXELS_PER_CELL: u32 = 3;
/// Largest accepted `pixels_per_cell` (larger values are clamped to it).
pub const MAX_PIXELS_PER_CELL: u32 = 32;

/// Odometry (dead-reckoning) track: red, as in botgui.
pub const ODOMETRY_COLOR: [u8; 3] = [230, 0, 0];
/// Ground-truth (TRUE_POSE) track: orange, as in botgui.
pub const TRUE_POSE_COLOR: [u8; 3] = [255, 165, 0];
/// SLAM pose track: purple, as in botgui.
pub const SLAM_POSE_COLOR: [u8; 3] = [120, 40, 200];
/// Planned path: green, as in botgui.
pub const PATH_COLOR: [u8; 3] = [0, 150, 0];
/// Particles: blue.
pub const PARTICLE_COLOR: [u8; 3] = [0, 90, 255];
/// Estimates made while the filter was not Tracking (searching or lost): magenta.
pub const LOST_POSE_COLOR: [u8; 3] = [230, 0, 200];
/// Frontier cells: cyan.
pub const FRONTIER_COLOR: [u8; 3] = [0, 200, 210];
/// Frontiers the explorer gave up although the planner reaches them (red).
pub const GIVEN_UP_COLOR: [u8; 3] = [230, 30, 30];

/// Heading tick length of [`MapImage::draw_pose`], in cells.
const POSE_TICK_CELLS: f64 = 4.0;

/// Why a picture could not be saved.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The PNG encoder refused the image.
    #[error("PNG encoding of a {width}x{height} image failed: {err}")]
    Encode {
        /// Image width in pixels.
        width: usize,
        /// Image height in pixels.
        height: usize,
        /// What the encoder said.
        err: png::EncodingError,
    },
    /// The image is too large for PNG (more than `u32::MAX` pixels a side).
    #[error("a {width}x{height} image is too large for PNG")]
    TooLarge {
        /// Image width in pixels.
        width: usize,
        /// Image height in pixels.
        height: usize,
    },
    /// The file could not be written.
    #[error("{}: {err}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        err: io::Error,
    },
}

/// The grey level of a cell with the given log odds: `128 - log_odds`, clamped.
#[inline]
pub fn cell_shade(log_odds: i8) -> u8 {
    (128 - i16::from(log_odds)).clamp(0, 255) as u8
}

/// An RGB picture of a grid that tracks, particles, cells and poses can be drawn on.
#[derive(Clone, Debug, PartialEq)]
pub struct MapImage {
    /// The grid drawn (its geometry).
    grid: GridGeometry,
    /// The pixel lattice: same origin, `pixels_per_cell` times finer.
    pixels: GridGeometry,
    /// Pixels per cell side.
    scale: usize,
    /// RGB bytes in the lattice's row-major order (bottom row first, y up); flipped to
    /// top first only when encoding.
    rgb: Vec<u8>,
}

impl MapImage {
    /// The picture of a grid, each cell a `pixels_per_cell` square (clamped to
    /// 1..=[`MAX_PIXELS_PER_CELL`]).
    pub fn new(grid: &OccupancyGrid, pixels_per_cell: u32) -> Self {
        let scale = pixels_per_cell.clamp(1, MAX_PIXELS_PER_CELL) as usize;
        let g = grid.geometry;
        let pixels = GridGeometry {
            width: g.width * scale,
            height: g.height * scale,
            meters_per_cell: g.meters_per_cell / scale as f64,
            ..g
        };
        let mut rgb = Vec::with_capacity(pixels.len() * 3);
        if g.width > 0 {
            for row in grid.cells.chunks(g.width) {
                // One pixel row of this cell row, repeated `scale` times.
                let line: Vec<u8> = row
                    .iter()
                    .flat_map(|&l| std::iter::repeat_n(cell_shade(l), 3 * scale))
                    .collect();
                for _ in 0..scale {
                    rgb.extend_from_slice(&line);
                }
            }
        }
        // A grid with fewer cells than its geometry says is padded as unknown.
        rgb.resize(pixels.len() * 3, cell_shade(0));
        Self {
            grid: g,
            pixels,
            scale,
            rgb,
        }
    }

    /// Image width in pixels.
    pub fn width(&self) -> usize {
        self.pixels.width
    }

    /// Image height in pixels.
    pub fn height(&self) -> usize {
        self.pixels.height
    }

    /// The colour at image column `column` and row `row` (row 0 at the top); `None`
    /// outside the image.
    pub fn pixel(&self, column: usize, row: usize) -> Option<[u8; 3]> {
        let y = self.pixels.height.checked_sub(row + 1)?;
        let i = self.pixels.index(Cell::new(column as i32, y as i32))?;
        Some([self.rgb[3 * i], self.rgb[3 * i + 1], self.rgb[3 * i + 2]])
    }

    /// Paints one lattice pixel (y up); off the image it does nothing.
    fn put(&mut self, p: Cell, color: [u8; 3]) {
        if let Some(i) = self.pixels.index(p) {
            self.rgb[3 * i..3 * i + 3].copy_from_slice(&color);
        }
    }

    /// Draws the segment between two world points, one pixel wide.
    fn draw_segment(&mut self, a: (f64, f64), b: (f64, f64), color: [u8; 3]) {
        let Some((a, b)) = clip_segment(a, b, &self.pixels) else {
            return;
        };
        let (from, to) = (self.pixels.cell_of(a.0, a.1), self.pixels.cell_of(b.0, b.1));
        walk_line(from, to, |p| {
            self.put(p, color);
            true
        });
    }

    /// Draws a filled disc of `radius_px` pixels (0: one pixel) around a world point.
    fn draw_disc(&mut self, x: f64, y: f64, radius_px: i32, color: [u8; 3]) {
        if !(x.is_finite() && y.is_finite()) {
            return;
        }
        let c = self.pixels.cell_of(x, y);
        for dy in -radius_px..=radius_px {
            for dx in -radius_px..=radius_px {
                if dx * dx + dy * dy <= radius_px * radius_px {
                    self.put(
                        Cell::new(c.x.saturating_add(dx), c.y.saturating_add(dy)),
                        color,
                    );
                }
            }
        }
    }

    /// Draws a track: the polyline through the poses' positions, one pixel wide (a
    /// single pose is one pixel).
    pub fn draw_track(&mut self, poses: &[Pose2], color: [u8; 3]) {
        if let [only] = poses {
            self.draw_disc(only.x, only.y, 0, color);
        }
        for w in poses.windows(2) {
            self.draw_segment((w[0].x, w[0].y), (w[1].x, w[1].y), color);
        }
    }

    /// Draws points (particles, world metres) as discs of `radius_px` pixels (0: one
    /// pixel; clamped to the image size).
    pub fn draw_points(&mut self, points: &[(f64, f64)], color: [u8; 3], radius_px: u32) {
        let limit = self.pixels.width.max(self.pixels.height);
        let r = (radius_px as usize).min(limit) as i32;
        for &(x, y) in points {
            self.draw_disc(x, y, r, color);
        }
    }

    /// Fills grid cells (frontiers) with a colour; cells off the grid are skipped.
    pub fn draw_cells(&mut self, cells: &[Cell], color: [u8; 3]) {
        let s = self.scale as i32;
        let grid = self.grid;
        for &c in cells.iter().filter(|&&c| grid.contains(c)) {
            for py in c.y * s..(c.y + 1) * s {
                for px in c.x * s..(c.x + 1) * s {
                    self.put(Cell::new(px, py), color);
                }
            }
        }
    }

    /// Draws a pose: a disc of `pixels_per_cell` pixels radius on its position and a
    /// heading tick 4 cells long.
    pub fn draw_pose(&mut self, pose: &Pose2, color: [u8; 3]) {
        self.draw_disc(pose.x, pose.y, self.scale as i32, color);
        let len = POSE_TICK_CELLS * self.grid.meters_per_cell;
        let (s, c) = pose.theta.sin_cos();
        self.draw_segment(
            (pose.x, pose.y),
            (pose.x + len * c, pose.y + len * s),
            color,
        );
    }

    /// The picture as PNG bytes (8-bit RGB, top row first).
    pub fn to_png(&self) -> Result<Vec<u8>, RenderError> {
        let (width, height) = (self.width(), self.height());
        let too_large = || RenderError::TooLarge { width, height };
        let w = u32::try_from(width).map_err(|_| too_large())?;
        let h = u32::try_from(height).map_err(|_| too_large())?;
        let row_bytes = 3 * width;
        let mut top_first = Vec::with_capacity(self.rgb.len());
        if row_bytes > 0 {
            for row in self.rgb.chunks(row_bytes).rev() {
                top_first.extend_from_slice(row);
            }
        }
        let mut out = Vec::new();
        let encode = |out: &mut Vec<u8>| -> Result<(), png::EncodingError> {
            let mut encoder = png::Encoder::new(out, w, h);
            encoder.set_color(png::ColorType::Rgb);
            encoder.set_depth(png::BitDepth::Eight);
            let mut writer = encoder.write_header()?;
            writer.write_image_data(&top_first)?;
            writer.finish()
        };
        encode(&mut out).map_err(|err| RenderError::Encode { width, height, err })?;
        Ok(out)
    }

    /// Saves the picture as a PNG file.
    pub fn save_png(&self, path: &Path) -> Result<(), RenderError> {
        let bytes = self.to_png()?;
        fs::write(path, bytes).map_err(|err| RenderError::Io {
            path: path.to_path_buf(),
            err,
        })
    }
}

/// Clips the world segment a-b to the pixel lattice grown by one pixel on every side
/// (Liang-Barsky); `None` when it misses or an end is not finite.
fn clip_segment(
    a: (f64, f64),
    b: (f64, f64),
    lattice: &GridGeometry,
) -> Option<((f64, f64), (f64, f64))> {
    if ![a.0, a.1, b.0, b.1].iter().all(|v| v.is_finite()) {
        return None;
    }
    let m = lattice.meters_per_cell;
    let (lo_x, lo_y) = (lattice.origin_x - m, lattice.origin_y - m);
    let hi_x = lattice.origin_x + (lattice.width + 1) as f64 * m;
    let hi_y = lattice.origin_y + (lattice.height + 1) as f64 * m;
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    // Each side: the segment is inside where p * t <= q.
    for (p, q) in [
        (-dx, a.0 - lo_x),
        (dx, hi_x - a.0),
        (-dy, a.1 - lo_y),
        (dy, hi_y - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else if p < 0.0 {
            t0 = t0.max(q / p);
        } else {
            t1 = t1.min(q / p);
        }
    }
    let at = |t: f64| (a.0 + t * dx, a.1 + t * dy);
    (t0 <= t1).then(|| (at(t0), at(t1)))
}

#[cfg(test)]
mod tests {
    use super::*;

    const RED: [u8; 3] = [255, 0, 0];

    /// A grid of 1 m cells with its origin at the world origin.
    fn grid(width: usize, height: usize, cells: Vec<i8>) -> OccupancyGrid {
        let geometry = GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            width,
            height,
            meters_per_cell: 1.0,
        };
        OccupancyGrid { geometry, cells }
    }

    fn grey(v: u8) -> [u8; 3] {
        [v; 3]
    }

    /// The image as rows of characters, top first: `#` for `color`, `.` otherwise.
    fn mask(img: &MapImage, color: [u8; 3]) -> Vec<String> {
        (0..img.height())
            .map(|r| {
                (0..img.width())
                    .map(|c| {
                        if img.pixel(c, r) == Some(color) {
                            '#'
                        } else {
                            '.'
                        }
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn shades() {
        assert_eq!(cell_shade(0), 128);
        assert_eq!(cell_shade(-127), 255);
        assert_eq!(cell_shade(-128), 255);
        assert_eq!(cell_shade(127), 1);
        assert_eq!(cell_shade(-20), 148);
    }

    #[test]
    fn cells_are_squares_with_y_up() {
        // Row y = 0: (-127, 0); row y = 1: (127, -20).
        let img = MapImage::new(&grid(2, 2, vec![-127, 0, 127, -20]), 2);
        assert_eq!((img.width(), img.height()), (4, 4));
        // The top image rows show grid row y = 1.
        for (c, r, want) in [
            (0, 0, 1),
            (1, 1, 1),
            (2, 0, 148),
            (3, 1, 148),
            (0, 2, 255),
            (1, 3, 255),
            (2, 2, 128),
            (3, 3, 128),
        ] {
            assert_eq!(img.pixel(c, r), Some(grey(want)), "pixel ({c}, {r})");
        }
        assert_eq!(img.pixel(4, 0), None);
        assert_eq!(img.pixel(0, 4), None);
    }

    #[test]
    fn track_points_and_cells() {
        let mut img = MapImage::new(&grid(2, 2, vec![0; 4]), 2);
        // Lattice pixels are 0.5 m: (0.1, 0.1) is pixel (0, 0), (1.9, 1.9) pixel (3, 3).
        img.draw_track(&[Pose2::new(0.1, 0.1, 0.0), Pose2::new(1.9, 1.9, 0.0)], RED);
        assert_eq!(mask(&img, RED), ["...#", "..#.", ".#..", "#..."]);

        let mut img = MapImage::new(&grid(2, 2, vec![0; 4]), 2);
        img.draw_points(&[(0.25, 1.75), (5.0, 5.0), (f64::NAN, 0.0)], RED, 0);
        img.draw_cells(&[Cell::new(1, 0), Cell::new(7, 0), Cell::new(-1, 0)], RED);
        assert_eq!(mask(&img, RED), ["#...", "....", "..##", "..##"]);

        let mut img = MapImage::new(&grid(5, 5, vec![0; 25]), 1);
        img.draw_points(&[(2.5, 2.5)], RED, 1);
        assert_eq!(
            mask(&img, RED),
            [".....", "..#..", ".###.", "..#..", "....."]
        );
    }

    #[test]
    fn pose_has_a_dot_and_a_heading_tick() {
        let mut img = MapImage::new(&grid(7, 7, vec![0; 49]), 1);
        img.draw_pose(&Pose2::new(2.5, 2.5, 0.0), RED);
        #[rustfmt::skip]
        let want = [
            ".......",
            ".......",
            ".......",
            "..#....",
            ".######",
            "..#....",
            ".......",
        ];
        assert_eq!(mask(&img, RED), want);
        let mut img = MapImage::new(&grid(7, 7, vec![0; 49]), 1);
        img.draw_pose(&Pose2::new(2.5, 2.5, std::f64::consts::FRAC_PI_2), RED);
        assert_eq!(
            mask(&img, RED),
            [
                "..#....", "..#....", "..#....", "..#....", ".###...", "..#....", "......."
            ]
        );
    }

    #[test]
    fn far_and_crossing_segments_are_clipped() {
        let mut img = MapImage::new(&grid(3, 3, vec![0; 9]), 1);
        // From far left to far right through row y = 1: only the visible pixels change.
        img.draw_track(
            &[Pose2::new(-1e12, 1.5, 0.0), Pose2::new(1e12, 1.5, 0.0)],
            RED,
        );
        img.draw_track(
            &[Pose2::new(-1e12, 1e12, 0.0), Pose2::new(-1e12, -1e12, 0.0)],
            RED,
        );
        img.draw_track(
            &[
                Pose2::new(f64::INFINITY, 0.0, 0.0),
                Pose2::new(0.5, 0.5, 0.0),
            ],
            RED,
        );
        assert_eq!(mask(&img, RED), ["...", "###", "..."]);
    }

    #[test]
    fn png_round_trips_through_the_decoder() {
        let mut img = MapImage::new(&grid(3, 2, vec![-100, 0, 100, 5, -5, 0]), 2);
        img.draw_cells(&[Cell::new(2, 1)], FRONTIER_COLOR);
        let bytes = img.to_png().unwrap();
        let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (6, 4));
        assert_eq!(
            (info.color_type, info.bit_depth),
            (png::ColorType::Rgb, png::BitDepth::Eight)
        );
        for r in 0..4 {
            for c in 0..6 {
                let i = 3 * (r * 6 + c);
                assert_eq!(
                    Some([buf[i], buf[i + 1], buf[i + 2]]),
                    img.pixel(c, r),
                    "pixel ({c}, {r})"
                );
            }
        }
        // Top-left pixel is cell (0, 1) = 5 log odds; top-right the frontier cell.
        assert_eq!(img.pixel(0, 0), Some(grey(123)));
        assert_eq!(img.pixel(5, 0), Some(FRONTIER_COLOR));
    }
}

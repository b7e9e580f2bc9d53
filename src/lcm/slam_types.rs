//! The MBot course's SLAM and planning LCM messages: `occupancy_grid_t` (SLAM_MAP),
//! `particles_t` of `particle_t` (SLAM_PARTICLES) and `robot_path_t` (CONTROLLER_PATH),
//! with conversion to the stack's [`OccupancyGrid`].
//!
//! Layouts and fingerprints: `../shared/data/README.md`, "LCM event log format", and
//! `assets/lcmtypes/*.lcm`. Nested structs (`particle_t`, `pose_xyt_t` inside arrays) are
//! encoded without their fingerprints, as LCM does.

use crate::lcm::codec::{
    DecodeError, Decoder, Encoder, LcmMessage, decode_stamped_list, encode_stamped_list,
};
use crate::lcm::types::PoseMsg;
use crate::mapping::grid::{GridGeometry, OccupancyGrid};

/// Bytes of one nested `pose_xyt_t` (no fingerprint).
const POSE_BYTES: usize = 8 + 3 * 4;

/// `occupancy_grid_t`: a log-odds map (channel SLAM_MAP). `num_cells` on the wire is
/// `cells.len()`; row-major, row 0 first, as in the course's `.map` files.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OccupancyGridMsg {
    /// µs.
    pub utime: i64,
    /// World x of cell (0, 0)'s lower-left corner, metres.
    pub origin_x: f32,
    /// World y of cell (0, 0)'s lower-left corner, metres.
    pub origin_y: f32,
    /// Cell side, metres.
    pub meters_per_cell: f32,
    /// Columns.
    pub width: i32,
    /// Rows.
    pub height: i32,
    /// Log odds, > 0 occupied, < 0 free, 0 unknown.
    pub cells: Vec<i8>,
}

impl LcmMessage for OccupancyGridMsg {
    const TYPE_NAME: &'static str = "occupancy_grid_t";
    const FINGERPRINT: u64 = 0xd544_7e49_4a66_cc92;

    fn decode_members(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        let (utime, origin_x, origin_y, meters_per_cell) = (d.i64()?, d.f32()?, d.f32()?, d.f32()?);
        let (width, height) = (d.i32()?, d.i32()?);
        let n = d.count("num_cells", 1)?;
        let cells = d.array(n, Decoder::i8)?;
        Ok(Self {
            utime,
            origin_x,
            origin_y,
            meters_per_cell,
            width,
            height,
            cells,
        })
    }

    fn encode_members(&self, out: &mut Vec<u8>) {
        out.put(&self.utime.to_be_bytes());
        for v in [self.origin_x, self.origin_y, self.meters_per_cell] {
            out.put(&v.to_be_bytes());
        }
        out.put(&self.width.to_be_bytes());
        out.put(&self.height.to_be_bytes());
        let n = out.put_count(self.cells.len());
        out.extend(self.cells.iter().take(n).map(|&c| c as u8));
    }
}

impl OccupancyGridMsg {
    /// The grid, after checking that `width * height == num_cells` and the cell size is
    /// positive (the wire format does not enforce either).
    pub fn to_grid(&self) -> Result<OccupancyGrid, DecodeError> {
        let inconsistent = |what: String| DecodeError::Inconsistent {
            type_name: Self::TYPE_NAME,
            what,
        };
        let (w, h) = match (usize::try_from(self.width), usize::try_from(self.height)) {
            (Ok(w), Ok(h)) if w.checked_mul(h) == Some(self.cells.len()) => (w, h),
            _ => {
                return Err(inconsistent(format!(
                    "width {} x height {} != num_cells {}",
                    self.width,
                    self.height,
                    self.cells.len()
                )));
            }
        };
        if !(self.meters_per_cell > 0.0 && self.meters_per_cell.is_finite()) {
            return Err(inconsistent(format!(
                "meters_per_cell {} is not positive",
                self.meters_per_cell
            )));
        }
        let geometry = GridGeometry {
            origin_x: f64::from(self.origin_x),
            origin_y: f64::from(self.origin_y),
            width: w,
            height: h,
            meters_per_cell: f64::from(self.meters_per_cell),
        };
        Ok(OccupancyGrid {
            geometry,
            cells: self.cells.clone(),
        })
    }

    /// A message from a grid (geometry rounded to f32; sizes saturate at `i32::MAX`).
    pub fn from_grid(grid: &OccupancyGrid, utime: i64) -> Self {
        let g = &grid.geometry;
        let side = |n: usize| i32::try_from(n).unwrap_or(i32::MAX);
        Self {
            utime,
            origin_x: g.origin_x as f32,
            origin_y: g.origin_y as f32,
            meters_per_cell: g.meters_per_cell as f32,
            width: side(g.width),
            height: side(g.height),
            cells: grid.cells.clone(),
        }
    }
}

/// `particle_t`: one weighted particle, only ever nested in [`ParticlesMsg`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ParticleMsg {
    /// Its pose.
    pub pose: PoseMsg,
    /// The pose of the particle it was drawn from.
    pub parent_pose: PoseMsg,
    /// Its weight.
    pub weight: f64,
}

/// Bytes of one nested `particle_t`.
const PARTICLE_BYTES: usize = 2 * POSE_BYTES + 8;

impl LcmMessage for ParticleMsg {
    const TYPE_NAME: &'static str = "particle_t";
    const FINGERPRINT: u64 = 0xacc8_b8b2_71c8_0480;

    fn decode_members(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        let pose = PoseMsg::decode_members(d)?;
        let parent_pose = PoseMsg::decode_members(d)?;
        Ok(Self {
            pose,
            parent_pose,
            weight: d.f64()?,
        })
    }

    fn encode_members(&self, out: &mut Vec<u8>) {
        self.pose.encode_members(out);
        self.parent_pose.encode_members(out);
        out.put(&self.weight.to_be_bytes());
    }
}

/// `particles_t`: the particle set (channel SLAM_PARTICLES).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParticlesMsg {
    /// µs.
    pub utime: i64,
    /// The particles (`num_particles` on the wire).
    pub particles: Vec<ParticleMsg>,
}

impl LcmMessage for ParticlesMsg {
    const TYPE_NAME: &'static str = "particles_t";
    const FINGERPRINT: u64 = 0xe2a7_67ec_6d2a_b420;

    fn decode_members(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        let (utime, particles) = decode_stamped_list(d, "num_particles", PARTICLE_BYTES)?;
        Ok(Self { utime, particles })
    }

    fn encode_members(&self, out: &mut Vec<u8>) {
        encode_stamped_list(out, self.utime, &self.particles);
    }
}

/// `robot_path_t`: a planned path (channel CONTROLLER_PATH).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RobotPathMsg {
    /// µs.
    pub utime: i64,
    /// The poses (`path_length` on the wire).
    pub path: Vec<PoseMsg>,
}

impl LcmMessage for RobotPathMsg {
    const TYPE_NAME: &'static str = "robot_path_t";
    const FINGERPRINT: u64 = 0xefad_f583_af37_4079;

    fn decode_members(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        let (utime, path) = decode_stamped_list(d, "path_length", POSE_BYTES)?;
        Ok(Self { utime, path })
    }

    fn encode_members(&self, out: &mut Vec<u8>) {
        encode_stamped_list(out, self.utime, &self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(utime: i64, x: f32) -> PoseMsg {
        PoseMsg {
            utime,
            x,
            y: -x,
            theta: 0.25,
        }
    }

    #[test]
    fn grid_exact_bytes_round_trip_and_conversion() {
        let m = OccupancyGridMsg {
            utime: 7,
            origin_x: -1.0,
            origin_y: 2.0,
            meters_per_cell: 0.5,
            width: 2,
            height: 1,
            cells: vec![-3, 127],
        };
        let b = m.encode();
        #[rustfmt::skip]
        assert_eq!(&b[8..], &[
            0, 0, 0, 0, 0, 0, 0, 7, 0xbf, 0x80, 0, 0, 0x40, 0, 0, 0, 0x3f, 0, 0, 0,
            0, 0, 0, 2, 0, 0, 0, 1, 0, 0, 0, 2, 0xfd, 0x7f,
        ]);
        assert_eq!(OccupancyGridMsg::decode(&b).unwrap(), m);
        let g = m.to_grid().unwrap();
        assert_eq!(
            (g.geometry.width, g.geometry.height, g.geometry.origin_x),
            (2, 1, -1.0)
        );
        assert_eq!(OccupancyGridMsg::from_grid(&g, 7), m);
        let bad = OccupancyGridMsg {
            height: 2,
            ..m.clone()
        };
        assert_eq!(
            bad.to_grid().unwrap_err().to_string(),
            "occupancy_grid_t: inconsistent message: width 2 x height 2 != num_cells 2"
        );
        assert!(
            OccupancyGridMsg {
                meters_per_cell: 0.0,
                ..m
            }
            .to_grid()
            .is_err()
        );
    }

    #[test]
    fn particles_round_trip_without_nested_fingerprints() {
        let p = ParticleMsg {
            pose: pose(1, 1.0),
            parent_pose: pose(0, 0.5),
            weight: 0.125,
        };
        let m = ParticlesMsg {
            utime: 11,
            particles: vec![p, ParticleMsg { weight: 0.875, ..p }],
        };
        let b = m.encode();
        assert_eq!(b.len(), 8 + 8 + 4 + 2 * PARTICLE_BYTES);
        assert_eq!(
            &b[20..28],
            &[0, 0, 0, 0, 0, 0, 0, 1],
            "nested pose starts with utime, no fingerprint"
        );
        assert_eq!(&b[60..68], &0.125f64.to_be_bytes());
        assert_eq!(ParticlesMsg::decode(&b).unwrap(), m);
        assert!(matches!(
            ParticlesMsg::decode(&b[..b.len() - 8]),
            Err(DecodeError::CountTooLarge {
                field: "num_particles",
                count: 2,
                ..
            })
        ));
    }

    #[test]
    fn path_round_trip_and_trailing_bytes() {
        let m = RobotPathMsg {
            utime: 3,
            path: vec![pose(3, 0.0), pose(3, 1.0), pose(3, 2.0)],
        };
        let mut b = m.encode();
        assert_eq!(b.len(), 20 + 3 * POSE_BYTES);
        assert_eq!(RobotPathMsg::decode(&b).unwrap(), m);
        b.push(0);
        assert!(matches!(
            RobotPathMsg::decode(&b),
            Err(DecodeError::TrailingBytes {
                offset: 80,
                extra: 1,
                ..
            })
        ));
        assert_eq!(
            RobotPathMsg::decode(&RobotPathMsg::default().encode()).unwrap(),
            RobotPathMsg::default()
        );
    }
}

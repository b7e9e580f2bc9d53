//! Test helper: LCM's type fingerprint, computed from the `.lcm` definitions in
//! `assets/lcmtypes/`, so the tests prove that those files (which CI feeds to lcm-gen)
//! hash to the fingerprints recorded in the course logs and hard-coded in `lcm_types`.
//!
//! The algorithm is lcm-gen's (`lcmgen.c`, `lcm_struct_hash`, and the generated
//! `_get_hash_recursive`): start from 0x12345678; for each member hash its name, its
//! type name if primitive, its number of dimensions, and each dimension's mode (0 const,
//! 1 variable) and size string, where `hash_update(v, c) = ((v << 8) ^ (v >> 55)) + c`
//! on a signed 64-bit `v` and a string is hashed as its length then its bytes. The
//! struct name and the package are not hashed. The fingerprint adds the recursive
//! fingerprint of every non-primitive member to that base hash and rotates left by one.

use std::collections::BTreeMap;

const PRIMITIVES: [&str; 9] = [
    "int8_t", "int16_t", "int32_t", "int64_t", "byte", "float", "double", "string", "boolean",
];

/// One member of a struct: name, type, and dimensions (`true` = variable, with size).
#[derive(Debug)]
struct Member {
    name: String,
    type_name: String,
    dims: Vec<(bool, String)>,
}

fn hash_update(v: i64, c: i64) -> i64 {
    // `>>` on i64 is arithmetic, as on lcm-gen's int64_t; a `char` adds its signed value.
    ((v << 8) ^ (v >> 55)).wrapping_add(c)
}

fn hash_string(v: i64, s: &str) -> i64 {
    // lcm-gen passes the length as a C `char`.
    let v = hash_update(v, i64::from(s.len() as u8 as i8));
    s.bytes().fold(v, |v, b| hash_update(v, i64::from(b as i8)))
}

fn base_hash(members: &[Member]) -> i64 {
    members.iter().fold(0x1234_5678, |mut v, m| {
        v = hash_string(v, &m.name);
        if PRIMITIVES.contains(&m.type_name.as_str()) {
            v = hash_string(v, &m.type_name);
        }
        v = hash_update(v, i64::from(m.dims.len() as u8 as i8));
        for (variable, size) in &m.dims {
            v = hash_update(v, i64::from(*variable));
            v = hash_string(v, size);
        }
        v
    })
}

/// The fingerprint of struct `name` among `defs` (recursion guarded like lcm-gen's
/// `parents` list).
fn lcm_fingerprint(
    name: &str,
    defs: &BTreeMap<String, Vec<Member>>,
    parents: &[&str],
) -> Result<u64, String> {
    if parents.contains(&name) {
        return Ok(0);
    }
    let members = defs
        .get(name)
        .ok_or_else(|| format!("unknown type {name}"))?;
    let mut h = base_hash(members) as u64;
    let mut inner = parents.to_vec();
    inner.push(name);
    for m in members
        .iter()
        .filter(|m| !PRIMITIVES.contains(&m.type_name.as_str()))
    {
        h = h.wrapping_add(lcm_fingerprint(&m.type_name, defs, &inner)?);
    }
    Ok(h.rotate_left(1))
}

/// Parses the subset of the LCM language the course uses: an optional `package`, then
/// `struct NAME { TYPE NAME [DIM]... ; ... }`, with `//` and `/* */` comments.
fn parse_lcm(text: &str) -> Result<(String, Vec<Member>), String> {
    let mut clean = String::new();
    let mut rest = text;
    while let Some(i) = rest.find('/') {
        clean.push_str(&rest[..i]);
        let tail = &rest[i..];
        rest = if tail.starts_with("//") {
            tail.find('\n').map_or("", |j| &tail[j..])
        } else if tail.starts_with("/*") {
            tail.find("*/")
                .map(|j| &tail[j + 2..])
                .ok_or("unclosed comment")?
        } else {
            return Err("stray '/'".into());
        };
    }
    clean.push_str(rest);
    let spaced: String = clean
        .chars()
        .flat_map(|c| {
            if "{}[];".contains(c) {
                vec![' ', c, ' ']
            } else {
                vec![c]
            }
        })
        .collect();
    let mut tokens = spaced.split_whitespace();
    let mut next = |what: &str| tokens.next().ok_or(format!("end of file, expected {what}"));
    let mut keyword = next("struct")?;
    if keyword == "package" {
        next("package name")?;
        if next(";")? != ";" {
            return Err("expected ';' after package".into());
        }
        keyword = next("struct")?;
    }
    if keyword != "struct" {
        return Err(format!("expected struct, found {keyword}"));
    }
    let name = next("struct name")?.to_string();
    if next("{")? != "{" {
        return Err("expected '{'".into());
    }
    let mut members = Vec::new();
    loop {
        let type_name = next("member type or '}'")?;
        if type_name == "}" {
            break;
        }
        if type_name == "const" {
            return Err("const members are not supported".into());
        }
        let member = next("member name")?.to_string();
        let mut dims = Vec::new();
        loop {
            match next("'[' or ';'")? {
                ";" => break,
                "[" => {
                    let size = next("array size")?.to_string();
                    if next("]")? != "]" {
                        return Err("expected ']'".into());
                    }
                    dims.push((!size.chars().all(|c| c.is_ascii_digit()), size));
                }
                t => return Err(format!("expected '[' or ';', found {t}")),
            }
        }
        members.push(Member {
            name: member,
            type_name: type_name.to_string(),
            dims,
        });
    }
    Ok((name, members))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lcm::codec::LcmMessage;
    use crate::lcm::lidar::LidarMsg;
    use crate::lcm::slam_types::{OccupancyGridMsg, ParticleMsg, ParticlesMsg, RobotPathMsg};
    use crate::lcm::types::{EncoderMsg, ImuMsg, MotorCommandMsg, PoseMsg, TimestampMsg};

    fn assets() -> BTreeMap<String, Vec<Member>> {
        definitions(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/lcmtypes"))
    }

    fn definitions(dir: &str) -> BTreeMap<String, Vec<Member>> {
        let mut defs = BTreeMap::new();
        let entries = std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{dir}: {e}"));
        for path in entries
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "lcm"))
        {
            let text = std::fs::read_to_string(&path).unwrap();
            let (name, members) =
                parse_lcm(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert_eq!(
                path.file_stem().unwrap().to_str(),
                Some(name.as_str()),
                "file named after its struct"
            );
            defs.insert(name, members);
        }
        defs
    }

    #[test]
    fn every_definition_hashes_to_the_readme_fingerprint() {
        let defs = assets();
        // The README table's fingerprints (particle_t is nested only, so not in it).
        let expected: [(&str, u64); 13] = [
            ("lidar_t", 0x89dc5b879a5056cf),
            ("pose_xyt_t", 0x1f317af1246276ac),
            ("odometry_t", 0x1f317af1246276ac),
            ("mbot_motor_command_t", 0xe817386df0c405a3),
            ("mbot_encoder_t", 0xa8b04e85ffa9d1d1),
            ("mbot_imu_t", 0x5d3f1ec742142382),
            ("timestamp_t", 0x4d0d41c1f105b12f),
            ("occupancy_grid_t", 0xd5447e494a66cc92),
            ("particles_t", 0xe2a767ec6d2ab420),
            ("robot_path_t", 0xefadf583af374079),
            ("particle_t", ParticleMsg::FINGERPRINT),
            // ../shared/docs/mbot-stack-2024.md, section 1.3 (the 2021 counterparts).
            ("exploration_status_t", 0x8d980c012cd857c6),
            ("message_received_t", 0x1eae5c6080a6edc7),
        ];
        assert_eq!(
            defs.len(),
            expected.len(),
            "exactly the course types: {:?}",
            defs.keys()
        );
        for (name, fp) in expected {
            assert_eq!(
                lcm_fingerprint(name, &defs, &[]),
                Ok(fp),
                "{name}: {:#018x}",
                fp
            );
        }
    }

    #[test]
    fn the_2024_definitions_hash_to_the_documented_fingerprints() {
        use crate::lcm::mbot2024::{
            ExplorationStatusMsg, MessageReceivedMsg, PlannerRequestMsg, SlamResetMsg,
            SlamStatusMsg, TwistMsg,
        };
        let defs = definitions(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/assets/lcmtypes/mbot2024"
        ));
        // ../shared/docs/mbot-stack-2024.md, section 1.3.
        let expected: [(&str, u64); 13] = [
            ("timestamp_t", 0x4d0d41c1f105b12f),
            ("pose2D_t", 0x1f317af1246276ac),
            ("twist2D_t", 0x85d72aee83523195),
            ("path2D_t", 0xefadf583af374079),
            ("lidar_t", 0x89dc5b879a5056cf),
            ("occupancy_grid_t", 0xd5447e494a66cc92),
            ("particle_t", 0xacc8b8b271c80480),
            ("particles_t", 0xe2a767ec6d2ab420),
            ("mbot_message_received_t", 0x1eae5c6080a6edc7),
            ("slam_status_t", 0xa45a83d6c1ab3dd6),
            ("mbot_slam_reset_t", 0x41b599f392e6d5c1),
            ("planner_request_t", 0xf0e8bae380b1d5fa),
            ("exploration_status_t", 0x046ac19319764a5d),
        ];
        assert_eq!(defs.len(), expected.len(), "{:?}", defs.keys());
        for (name, fp) in expected {
            assert_eq!(
                lcm_fingerprint(name, &defs, &[]),
                Ok(fp),
                "{name}: {:#018x}",
                fp
            );
        }
        for (name, constant) in [
            (TwistMsg::TYPE_NAME, TwistMsg::FINGERPRINT),
            (SlamStatusMsg::TYPE_NAME, SlamStatusMsg::FINGERPRINT),
            (SlamResetMsg::TYPE_NAME, SlamResetMsg::FINGERPRINT),
            (PlannerRequestMsg::TYPE_NAME, PlannerRequestMsg::FINGERPRINT),
            (
                MessageReceivedMsg::TYPE_NAME,
                MessageReceivedMsg::FINGERPRINT,
            ),
            (
                ExplorationStatusMsg::TYPE_NAME,
                ExplorationStatusMsg::FINGERPRINT,
            ),
        ] {
            assert_eq!(lcm_fingerprint(name, &defs, &[]), Ok(constant), "{name}");
        }
    }

    #[test]
    fn rust_constants_match_the_definitions() {
        let defs = assets();
        let fp = |name| lcm_fingerprint(name, &defs, &[]).unwrap();
        for (name, constant) in [
            (LidarMsg::TYPE_NAME, LidarMsg::FINGERPRINT),
            (PoseMsg::TYPE_NAME, PoseMsg::FINGERPRINT),
            (MotorCommandMsg::TYPE_NAME, MotorCommandMsg::FINGERPRINT),
            (EncoderMsg::TYPE_NAME, EncoderMsg::FINGERPRINT),
            (ImuMsg::TYPE_NAME, ImuMsg::FINGERPRINT),
            (TimestampMsg::TYPE_NAME, TimestampMsg::FINGERPRINT),
            (OccupancyGridMsg::TYPE_NAME, OccupancyGridMsg::FINGERPRINT),
            (ParticleMsg::TYPE_NAME, ParticleMsg::FINGERPRINT),
            (ParticlesMsg::TYPE_NAME, ParticlesMsg::FINGERPRINT),
            (RobotPathMsg::TYPE_NAME, RobotPathMsg::FINGERPRINT),
        ] {
            assert_eq!(fp(name), constant, "{name}");
        }
    }

    #[test]
    fn hash_depends_on_member_names_not_struct_or_package() {
        let a = parse_lcm("package x; struct a { int64_t utime; }").unwrap();
        let b = parse_lcm("struct b { int64_t utime; } // note").unwrap();
        let c = parse_lcm("/* c */ struct c { int64_t time; }").unwrap();
        assert_eq!(base_hash(&a.1), base_hash(&b.1));
        assert_ne!(base_hash(&a.1), base_hash(&c.1));
        assert!(parse_lcm("struct d { const int32_t K = 1; }").is_err());
        assert!(parse_lcm("struct e { float v[3] }").is_err());
    }
}

//! ROS map_server maps: YAML text, a NUL byte, the PGM bytes.
#![no_main]

#[path = "../../tests/parser_harness/mod.rs"]
mod parser_harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = parser_harness::check(&parser_harness::ROS_MAP, data);
});

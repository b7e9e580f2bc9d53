//! CARMEN logs, relations and TUM trajectories; the first byte picks which.
#![no_main]

#[path = "../../tests/parser_harness/mod.rs"]
mod parser_harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| parser_harness::fuzz_one_of(
    parser_harness::CARMEN_FILES,
    data
));

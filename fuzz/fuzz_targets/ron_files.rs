//! Scenario, stack configuration and recording RON files; the first byte picks which.
#![no_main]

#[path = "../../tests/parser_harness/mod.rs"]
mod parser_harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| parser_harness::fuzz_one_of(
    parser_harness::RON_FILES,
    data
));

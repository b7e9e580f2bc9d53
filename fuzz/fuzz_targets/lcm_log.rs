//! LCM event logs: the container, every event decoded by its channel, the replay stream.
#![no_main]

#[path = "../../tests/parser_harness/mod.rs"]
mod parser_harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = parser_harness::check(&parser_harness::LCM_LOG, data);
});

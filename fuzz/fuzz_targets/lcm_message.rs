//! LCM messages of each course type (first byte), decoded and re-encoded.
#![no_main]

#[path = "../../tests/parser_harness/mod.rs"]
mod parser_harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = parser_harness::check(&parser_harness::LCM_MESSAGE, data);
});

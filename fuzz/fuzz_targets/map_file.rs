//! Course `.map` files (bytes), and their round trip through the writer.
#![no_main]

#[path = "../../tests/parser_harness/mod.rs"]
mod parser_harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = parser_harness::check(&parser_harness::MAP_FILE, data);
});

//! Fuzz target: `load-image`'s run on arbitrary file bytes (PNG and JPEG decoding, EXIF
//! orientation, the truncation check, limits).
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../support.rs"]
mod stylfab_fuzz_support;

fuzz_target!(|data: &[u8]| {
    stylfab_fuzz_support::node_on_file("load-image", data, &[]);
});

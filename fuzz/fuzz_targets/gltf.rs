//! Fuzz target: `load-mesh`'s run on arbitrary bytes read as glTF or GLB.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../support.rs"]
mod stylfab_fuzz_support;

fuzz_target!(|data: &[u8]| {
    stylfab_fuzz_support::node_on_file("load-mesh", data, &[("format", "gltf")]);
});

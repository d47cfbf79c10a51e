//! Fuzz target: the recipe parser and validator on arbitrary bytes. The input is the recipe
//! text, optionally followed by a NUL byte and `--set` overrides, one per line.
#![no_main]

use libfuzzer_sys::fuzz_target;
use stylfab_fuzz_support::recipe_input;

#[path = "../support.rs"]
mod stylfab_fuzz_support;

fuzz_target!(|data: &[u8]| {
    recipe_input(data);
});

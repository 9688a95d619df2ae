//! Fuzz target: see `nomsens_fuzz::check_discretize`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    nomsens_fuzz::check_discretize(data);
});

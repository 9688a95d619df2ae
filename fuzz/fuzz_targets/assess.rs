//! Fuzz target: see `nomsens_fuzz::check_assess`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    nomsens_fuzz::check_assess(&nomsens_fuzz::scratch_dir(), data);
});

//! Fuzz target: see `nomsens_fuzz::check_config`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    nomsens_fuzz::check_config(&nomsens_fuzz::scratch_dir(), data);
});

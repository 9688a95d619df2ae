//! Fuzz target: see `nomsens_fuzz::check_assess_mimo`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    nomsens_fuzz::check_assess_mimo(&nomsens_fuzz::scratch_dir(), data);
});

//! Fuzz target: see `nomsens_fuzz::check_step_table`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    nomsens_fuzz::check_step_table(&nomsens_fuzz::scratch_dir(), data);
});

//! Fuzz target: see `nomsens_fuzz::check_output_folder`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    nomsens_fuzz::check_output_folder(&nomsens_fuzz::scratch_dir(), data);
});

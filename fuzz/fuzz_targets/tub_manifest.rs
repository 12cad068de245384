//! A donkeycar tub's `manifest.json`, read and rewritten with a delete.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pitwall::fuzzing;

fuzz_target!(|data: &[u8]| fuzzing::tub_file(&fuzzing::scratch_dir(), fuzzing::TubFile::Manifest, data));

//! A donkeycar tub's catalog of JSON-line records.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pitwall::fuzzing;

fuzz_target!(|data: &[u8]| fuzzing::tub_file(&fuzzing::scratch_dir(), fuzzing::TubFile::Catalog, data));

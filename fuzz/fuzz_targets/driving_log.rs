//! `driving_log.csv` in a session, every Udacity variant.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pitwall::fuzzing;

fuzz_target!(|data: &[u8]| fuzzing::session_file(&fuzzing::scratch_dir(), fuzzing::SessionFile::DrivingLog, data));

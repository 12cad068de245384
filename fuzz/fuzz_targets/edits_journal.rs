//! `edits.jsonl`, the edit journal, in a session.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pitwall::fuzzing;

fuzz_target!(|data: &[u8]| fuzzing::session_file(&fuzzing::scratch_dir(), fuzzing::SessionFile::Edits, data));

//! Keymap files, resolved over the default keymap.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pitwall::fuzzing;

fuzz_target!(|data: &[u8]| fuzzing::keymap_file(&fuzzing::scratch_dir(), data));

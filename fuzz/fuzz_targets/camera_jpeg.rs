//! Camera JPEGs, corrupt and truncated ones among them.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pitwall::fuzzing;

fuzz_target!(|data: &[u8]| fuzzing::camera_jpeg(data));

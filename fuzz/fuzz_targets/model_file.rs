//! Model files: the safetensors header, pitwall's metadata, the tensors.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pitwall::fuzzing;

fuzz_target!(|data: &[u8]| fuzzing::model_file(&fuzzing::scratch_dir(), data));

//! The Donkey simulator's protocol, server side: whatever a client sends.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pitwall::fuzzing;

fuzz_target!(|data: &[u8]| {
    let _ = fuzzing::donkey_server(data);
});

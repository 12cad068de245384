//! The Donkey simulator's protocol, client side: whatever a simulator sends.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pitwall::fuzzing;

fuzz_target!(|data: &[u8]| {
    let _ = fuzzing::donkey_client(data);
});

//! A server's bytes on the connection of `pitwall sim connect`, after the upgrade.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pitwall::fuzzing;

fuzz_target!(|data: &[u8]| {
    let _ = fuzzing::udacity_client(data);
});

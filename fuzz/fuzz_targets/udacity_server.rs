//! A simulator's bytes on a connection to `pitwall serve`: the upgrade, frames, packets.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pitwall::fuzzing;

fuzz_target!(|data: &[u8]| {
    let _ = fuzzing::udacity_server(data);
});

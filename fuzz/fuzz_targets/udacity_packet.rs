//! Engine.IO and Socket.IO packets as the Unity simulator and drive.py servers send them.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pitwall::fuzzing;

fuzz_target!(|data: &[u8]| fuzzing::udacity_packet(data));

//! The Donkey simulator's protocol (sdsandbox, the Unity simulator behind gym-donkeycar and
//! donkeycar's simulator part): [`wire`] the messages, [`server`] the built-in simulator
//! behind them.

pub mod server;
pub mod wire;

//! The Donkey simulator's protocol (sdsandbox, the Unity simulator behind gym-donkeycar and
//! donkeycar's simulator part): [`wire`] the messages, [`server`] the built-in simulator
//! behind them, [`client`] the Donkey simulator as the drive screen's link.

pub mod client;
pub mod server;
pub mod wire;

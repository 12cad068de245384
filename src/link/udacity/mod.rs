//! The Udacity Unity simulator's protocol (Engine.IO 3 and Socket.IO 2 over a websocket): the
//! wire format, the server the sim connects to, and the built-in simulator as a client of
//! `drive.py`-style servers.

pub mod client;
pub mod quick_ack;
pub mod server;
pub mod wire;

pub use server::{Responder, ServerConfig, ServerEvent, UdacityServer};
pub use wire::Telemetry;

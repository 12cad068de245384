//! Simulator links: how pitwall talks to simulators over a network. [`udacity`] speaks the
//! Unity simulator's Socket.IO protocol, in both roles.

pub mod udacity;

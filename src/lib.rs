//! pitwall: train end-to-end driving networks with an expert in the loop, from one terminal.
//!
//! The library holds everything; `main.rs` only parses the command line and calls [`cli::run`].
//! [`sim`] is the built-in simulator that every other part drives.

pub mod bench;
pub mod cli;
pub mod dagger;
pub mod errors;
pub mod eval;
pub mod files;
pub mod fuzzing;
pub mod input;
pub mod jobs;
pub mod link;
pub mod model;
pub mod plot;
pub mod recording;
pub mod sim;
pub mod study;
pub mod threads;
pub mod train;
pub mod tui;
pub mod workspace;

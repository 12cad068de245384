//! Expert input: keys and gamepad buttons to [`Action`]s through a keymap, and held keys or
//! analog axes to shaped [`Controls`](crate::sim::Controls).
//!
//! Nothing here draws or reads a terminal; the TUI feeds it events with their times.

pub mod action;
mod bindings;
pub mod gamepad;
pub mod keyboard;
pub mod keymap;
mod keymap_file;
pub mod keys;

pub use action::Action;
pub use keymap::{Keymap, KeymapChoice, KeymapError};

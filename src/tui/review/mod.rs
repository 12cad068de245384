//! The review screen: scrub through a recorded session, select stretches, delete, restore, tag
//! and relabel them, overdub new labels live, undo and redo, with the model's predictions on
//! the timeline when one is loaded. Every edit is a journal line (`edits.jsonl`); the
//! recording's own files are never rewritten.
//!
//! Same shape as the drive screen: named threads (terminal input, tick, gamepad, frame loader,
//! predictor) feed one event channel; [`ReviewApp::update`](app::ReviewApp::update) is pure;
//! the loop in [`session`] executes its commands and draws from `&ReviewApp`.

mod actions;
pub mod app;
pub mod diagnostics;
mod diagnostics_panel;
pub mod loader;
pub mod marks;
mod predictor;
pub mod render;
pub mod session;
pub mod timeline;

pub use app::{ReviewApp, ReviewCommand};
pub use session::{Drawn, ReviewOptions, Trace, describe, review, run};

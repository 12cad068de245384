//! The review screen: scrub through a recorded session, select stretches, delete, restore, tag
//! and relabel them, overdub new labels live, undo and redo, with the model's predictions on
//! the timeline when one is loaded. Every edit is a journal line (`edits.jsonl`); the
//! recording's own files are never rewritten.
//!
//! A screen of the one loop: [`ReviewApp`] is its state and its pure
//! [`update`](app::ReviewApp::update); while it shows, the loop runs its [`desk`] (the journal,
//! the "frame-loader" and "predictor" threads) and draws it from `&ReviewApp`. `pitwall review`
//! runs the same loop with review alone (`tui::session::review`).

mod actions;
pub mod app;
pub mod desk;
pub mod diagnostics;
mod diagnostics_panel;
pub mod journal_update;
pub mod loader;
pub mod map;
pub mod marks;
mod predictor;
pub mod render;
pub mod timeline;

pub use app::{ReviewApp, ReviewCommand};

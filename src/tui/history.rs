//! The history screen's state: the workspace history as the iterations table (which data made
//! which model, and how it drove), opened over the drive screen with the sim paused. Its keys
//! are the keymap's `[history]` section.

use crate::eval::history::Iteration;

/// The history on screen.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HistoryView {
    /// One row per model, oldest first; `None` until the workspace thread has read the log.
    pub rows: Option<Vec<Iteration>>,
    /// Lines of the log that could not be read.
    pub warnings: Vec<String>,
}

//! What the review screen learns when its journal changes: the new effective view, what undo
//! and redo would do now, and a line for the log.

use crate::recording::view::EffectiveView;

/// The journal as the loop last saw it.
#[derive(Debug, Clone, PartialEq)]
pub struct JournalUpdate {
    /// The effective view at the new revision.
    pub view: EffectiveView,
    /// What undo would undo.
    pub undo: Option<String>,
    /// What redo would redo.
    pub redo: Option<String>,
    /// What happened, for the log.
    pub message: String,
}

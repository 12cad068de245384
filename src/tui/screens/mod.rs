//! Screens of the drive session: the drive screen and, over the same loop, the train screen
//! (review runs its own loop on the same terminal; see `tui::review`).

pub mod drive;
pub mod history;
pub mod overlays;
pub mod train;
pub mod train_eval;

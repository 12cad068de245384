//! How the screens over the drive screen are drawn, each from `&App`: the drive screen with its
//! overlays (help, calibration, the track map, the session picker), the history and the train
//! screen. Review
//! draws itself (`tui::review::render`).

pub mod drive;
pub mod history;
pub mod map;
pub mod overlays;
pub mod train;
pub mod train_eval;

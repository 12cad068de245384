//! The train screen's state ([`state`]), its part of `App::update` ([`handlers`]) and the
//! "train" worker thread ([`worker`]). The screen itself is drawn by
//! `tui::screens::train`. Training runs on its thread while the user drives or reviews; the
//! run's state lives in the app, so leaving the screen loses nothing.

pub mod compare;
pub mod handlers;
pub mod state;
pub mod worker;

pub use state::{TrainRequest, TrainRun, TrainScreen, TrainUpdate};
pub use worker::TrainWorker;

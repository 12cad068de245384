//! The terminal UI: the drive, picker, history, train and review screens over one loop.
//!
//! Data flow: named threads (terminal input, tick, gamepad, simulator link, recorder, the
//! workspace reader, and while review shows its frame loader and predictor) send stamped
//! [`Event`](event::Event)s into one channel; the loop in [`session`] blocks on it, drains what
//! is pending, applies each event with the pure [`App::update`](app::App::update), executes the
//! returned [`Command`]s at once (so the control path never waits for a redraw), and draws the
//! [`Screen`](screen::Screen) on show from `&App`. `docs/architecture.md` has the picture.

pub mod app;
pub mod command;
pub mod control;
mod drive;
pub mod event;
pub mod event_log;
pub mod history;
pub mod laps;
pub mod live_eval;
pub mod picker;
pub mod practice;
pub mod recording_setup;
pub mod review;
pub mod screen;
pub mod screens;
pub mod session;
pub mod terminal;
pub mod theme;
pub mod timing;
pub mod training;
pub mod widgets;

pub use app::App;
pub use command::Command;
pub use session::{DriveOptions, Inputs, KeyWait, ReviewOptions, SimChoice, Trace, drive, run};

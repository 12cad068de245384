//! The terminal UI: the drive screen, the train screen over the same loop, and review.
//!
//! Data flow: named threads (terminal input, tick, gamepad, simulator link,
//! recorder) send stamped [`Event`](event::Event)s into one channel; the loop in [`session`]
//! blocks on it, drains what is pending, applies each event with the pure
//! [`App::update`](app::App::update), executes the returned commands at once (so the control
//! path never waits for a redraw), and draws at most 30 times a second from `&App`.

pub mod app;
pub mod control;
pub mod event;
pub mod event_log;
mod handlers;
pub mod history;
pub mod laps;
pub mod live_eval;
pub mod recording_setup;
pub mod review;
pub mod screens;
pub mod session;
pub mod terminal;
pub mod theme;
pub mod timing;
pub mod training;
pub mod widgets;
pub mod workspace;

pub use app::{App, Command};
pub use session::{DriveOptions, Inputs, SimChoice, drive, run};

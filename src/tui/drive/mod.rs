//! The drive screen's part of [`App::update`](crate::tui::App::update), and what the shared
//! state does with what arrives whichever screen shows: keys by screen and the switches between
//! screens ([`keys`]), one-shot actions ([`actions`]), frames, decisions and the recorder's
//! reports ([`frames`]), the live evaluation ([`evaluation`]) and practice from a failure
//! ([`practice`]). It is drawn by
//! `tui::screens::drive`.

mod actions;
mod evaluation;
mod frames;
mod keys;
mod practice;

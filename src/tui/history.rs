//! The laps/history screen's part of [`App::update`]: the workspace history as the iterations
//! table (which data made which model, and how it drove), opened over the drive screen with
//! the sim paused, like the train screen.

use crossterm::event::{KeyCode, KeyEvent, KeyEventKind};

use super::app::{App, Command, Recording};
use crate::eval::history::Iteration;
use crate::input::Action;
use crate::input::keys::KeyChord;
use crate::link::LinkCommand;

/// The history on screen.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HistoryView {
    /// One row per model, oldest first; `None` until the loop has read the log.
    pub rows: Option<Vec<Iteration>>,
    /// Lines of the log that could not be read.
    pub warnings: Vec<String>,
}

impl App {
    /// Opens the history (the loop reads it) or closes it.
    pub(super) fn toggle_history(&mut self, out: &mut Vec<Command>) {
        if self.history.is_some() {
            self.close_history(out);
            return;
        }
        if !matches!(self.recording, Recording::Off) || self.evaluation.is_some() {
            self.say("the history pauses the sim: stop recording or evaluating first");
            return;
        }
        self.history = Some(HistoryView::default());
        out.push(Command::Link(LinkCommand::Pause(true)));
        out.push(Command::LoadHistory);
    }

    fn close_history(&mut self, out: &mut Vec<Command>) {
        self.history = None;
        out.push(Command::Link(LinkCommand::Pause(self.paused)));
    }

    /// The loop's answer to [`Command::LoadHistory`].
    pub(super) fn history_loaded(&mut self, rows: Vec<Iteration>, warnings: Vec<String>) {
        if let Some(view) = &mut self.history {
            view.rows = Some(rows);
            view.warnings = warnings;
        }
    }

    /// Keys while the history is shown: its own key or esc closes it, quit quits.
    pub(super) fn history_key(&mut self, t: f64, key: &KeyEvent, out: &mut Vec<Command>) {
        if key.kind == KeyEventKind::Release {
            return;
        }
        let action = KeyChord::from_event(key).and_then(|c| self.keymap.keys.get(&c).copied());
        match action {
            Some(Action::Quit) => self.action(t, Action::Quit, out),
            Some(Action::History) => self.close_history(out),
            _ if key.code == KeyCode::Esc => self.close_history(out),
            _ => {}
        }
    }
}

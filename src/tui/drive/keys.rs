//! Keys, by the screen on show, each from its own section of the keymap; and the switches
//! between screens: the picker, the history and review open over the drive screen and return
//! to it (the train screen's own are in `tui::training::handlers`).

use std::collections::BTreeMap;
use std::sync::Arc;

use crossterm::event::{KeyEvent, KeyEventKind};

use crate::input::Action;
use crate::input::keyboard::KeyReporting;
use crate::input::keys::KeyChord;
use crate::link::LinkCommand;
use crate::recording::reader::Session;
use crate::tui::app::{AfterReview, App, Recording};
use crate::tui::command::Command;
use crate::tui::control::Mode;
use crate::tui::event::{Event, Input};
use crate::tui::history::HistoryView;
use crate::tui::picker::{Picker, PickerOutcome};
use crate::tui::review::ReviewApp;
use crate::tui::screen::Screen;
use crate::workspace::SessionSummary;

impl App {
    /// A key, for the screen on show.
    pub(crate) fn key(&mut self, t: f64, key: &KeyEvent, out: &mut Vec<Command>) {
        match &self.screen {
            Screen::Drive => self.drive_key(t, key, out),
            Screen::Train => self.train_key(t, key, out),
            Screen::Review(_) => self.review_update(t, Event::Input(Input::Key(*key)), out),
            Screen::Picker(_) | Screen::History(_) if key.kind == KeyEventKind::Release => {}
            Screen::Picker(_) => {
                let action = action_in(&self.keymap.picker_keys, key);
                self.picker_key(t, action, out);
            }
            Screen::History(_) => match action_in(&self.keymap.history_keys, key) {
                Some(Action::Back) => self.close_history(out),
                Some(Action::Quit) => self.action(t, Action::Quit, out),
                _ => {}
            },
        }
    }

    fn drive_key(&mut self, t: f64, key: &KeyEvent, out: &mut Vec<Command>) {
        let Some(action) = action_in(&self.keymap.keys, key) else { return };
        match key.kind {
            KeyEventKind::Release => {
                self.control.keyboard.release(action, t);
                self.refresh(t, false, out);
            }
            // With release events a repeat changes nothing; without them repeats arrive as presses.
            KeyEventKind::Repeat
                if self.control.keyboard.reporting() == KeyReporting::PressRelease => {}
            KeyEventKind::Press | KeyEventKind::Repeat => {
                if action.is_held() {
                    if self.control.mode == Mode::Autonomous {
                        // Take over from where the model was, so the car neither lurches nor
                        // coasts; the press then acts on top of that.
                        let executed =
                            self.last_frame.as_ref().map(|f| f.executed).unwrap_or_default();
                        self.control.keyboard.seed(executed, t);
                    }
                    self.control.pending_input_t = Some(t);
                    self.control.keyboard.press(action, t);
                    self.refresh(t, true, out);
                } else if key.kind == KeyEventKind::Press {
                    self.action(t, action, out);
                }
            }
        }
    }

    fn picker_key(&mut self, t: f64, action: Option<Action>, out: &mut Vec<Command>) {
        let Screen::Picker(picker) = &mut self.screen else { return };
        let Some(action) = action else { return };
        match picker.act(action) {
            PickerOutcome::Open => {}
            PickerOutcome::Closed => self.screen = Screen::Drive,
            PickerOutcome::Chosen(path) => {
                self.screen = Screen::Drive;
                out.push(Command::OpenSession { path, frame: 0 });
            }
            PickerOutcome::Quit => {
                self.screen = Screen::Drive;
                self.action(t, Action::Quit, out);
            }
        }
    }

    /// The workspace thread's answer to [`Command::ListSessions`]: the picker opens over the
    /// drive screen, unless the user has moved on meanwhile.
    pub(crate) fn sessions_listed(&mut self, sessions: Vec<SessionSummary>) {
        if !matches!(self.screen, Screen::Drive) {
            return;
        }
        match Picker::new(sessions) {
            Some(picker) => self.screen = Screen::Picker(picker),
            None => self.say("no sessions in the workspace yet: record one with r"),
        }
    }

    /// Opens the history (the workspace thread reads it) or closes it.
    pub(crate) fn toggle_history(&mut self, out: &mut Vec<Command>) {
        if matches!(self.screen, Screen::History(_)) {
            self.close_history(out);
            return;
        }
        if !matches!(self.recording, Recording::Off) || self.evaluation.is_some() {
            self.say("the history pauses the sim: stop recording or evaluating first");
            return;
        }
        self.screen = Screen::History(HistoryView::default());
        out.push(Command::Link(LinkCommand::Pause(true)));
        out.push(Command::LoadHistory);
    }

    fn close_history(&mut self, out: &mut Vec<Command>) {
        self.screen = Screen::Drive;
        out.push(Command::Link(LinkCommand::Pause(self.paused)));
    }

    /// The workspace thread opened a session: review shows it, the sim pauses, and the loop
    /// starts the session's desk and decodes the first frames.
    pub(crate) fn open_review(
        &mut self,
        session: Arc<Session>,
        frame: usize,
        out: &mut Vec<Command>,
    ) {
        let undo = session.journal.undoable().map(ToString::to_string);
        let redo = session.journal.redoable().map(ToString::to_string);
        let mut review = ReviewApp::new(self.keymap.clone(), session.clone(), undo, redo);
        review.control.keyboard.set_reporting(self.control.keyboard.reporting());
        review.now = self.now;
        out.push(Command::Link(LinkCommand::Pause(true)));
        out.push(Command::StartReview(session));
        let mut first = Vec::new();
        review.seek(frame, &mut first);
        out.extend(first.into_iter().map(Command::Review));
        self.screen = Screen::Review(Box::new(review));
    }

    /// Hands an event to the review screen, and leaves it when it quits.
    pub(crate) fn review_update(&mut self, t: f64, event: Event, out: &mut Vec<Command>) {
        let Screen::Review(review) = &mut self.screen else { return };
        out.extend(review.update(t, event).into_iter().map(Command::Review));
        if !review.quitting {
            return;
        }
        match self.after_review {
            // The final state keeps the review, for whoever ran it.
            AfterReview::Quit => self.quitting = true,
            AfterReview::Drive => {
                let message = format!(
                    "back from review of {} (rev {})",
                    review.session.dir.display(),
                    review.view.revision
                );
                self.screen = Screen::Drive;
                self.say(message);
                out.push(Command::CloseReview);
                out.push(Command::Link(LinkCommand::Pause(self.paused)));
            }
        }
    }
}

/// The action `key` is bound to in one section of the keymap.
fn action_in(section: &BTreeMap<KeyChord, Action>, key: &KeyEvent) -> Option<Action> {
    KeyChord::from_event(key).and_then(|c| section.get(&c).copied())
}

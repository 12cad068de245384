//! The review screen's side of the loop while it is open: the session's journal (every edit
//! validated, then one synced line), the "frame-loader" thread and, with a model loaded, the
//! "predictor" thread. Closing the desk stops and joins both, so leaving review leaves the
//! threads that ran before it.

use std::path::PathBuf;
use std::sync::Arc;

use super::app::ReviewCommand;
use super::journal_update::JournalUpdate;
use super::loader::FrameLoader;
use super::predictor::Predictor;
use crate::recording::edits::Edit;
use crate::recording::journal::Journal;
use crate::recording::reader::Session;
use crate::recording::view::EffectiveView;
use crate::tui::event::{Event, EventSender, Notice, ReviewEvent};

/// The open review's journal and workers.
#[derive(Debug)]
pub struct ReviewDesk {
    session: Arc<Session>,
    journal: Journal,
    loader: FrameLoader,
    predictor: Option<Predictor>,
    events: EventSender,
}

impl ReviewDesk {
    /// Starts the loader (and the predictor, given a model) for `session`.
    pub fn open(
        session: Arc<Session>,
        model: Option<PathBuf>,
        events: EventSender,
    ) -> std::io::Result<Self> {
        let frames = events.clone();
        let loader = FrameLoader::spawn(move |frame| {
            frames.send(Event::Review(ReviewEvent::FrameImages(Box::new(frame))))
        })?;
        let predictor =
            model.map(|m| Predictor::spawn(m, session.clone(), events.clone())).transpose()?;
        Ok(Self { journal: session.journal.clone(), session, loader, predictor, events })
    }

    /// Executes one of the review screen's commands.
    pub fn execute(&mut self, command: ReviewCommand) {
        match command {
            ReviewCommand::Load(requests) => self.loader.request(requests),
            ReviewCommand::Edit(edit) => {
                let result = edit
                    .validate(self.session.frames.len())
                    .and_then(|()| self.journal.push(edit.clone()));
                match result {
                    Ok(rev) => self.publish(format!("rev {rev}: {edit}")),
                    Err(e) => self.tell(Notice::error(format!("edit not saved: {e}"))),
                }
            }
            ReviewCommand::Undo
                if matches!(
                    self.journal.undoable(),
                    Some(Edit::Tag { tag, .. }) if crate::dagger::is_intervention_tag(tag)
                ) =>
            {
                self.tell(Notice::warning(
                    "nothing more to undo: the edits before are the recorder's intervention \
                     tags, which training uses (delete or retag frames to change them)",
                ));
            }
            ReviewCommand::Undo | ReviewCommand::Redo => {
                let undo = command == ReviewCommand::Undo;
                let what = if undo { self.journal.undoable() } else { self.journal.redoable() }
                    .map(ToString::to_string);
                let result = if undo { self.journal.undo() } else { self.journal.redo() };
                match (result, what) {
                    (Ok(Some(_)), Some(what)) => {
                        self.publish(format!("{} {what}", if undo { "undid" } else { "redid" }));
                    }
                    (Ok(_), _) => self.tell(Notice::warning(format!(
                        "nothing to {}",
                        if undo { "undo" } else { "redo" }
                    ))),
                    (Err(e), _) => self.tell(Notice::error(format!("journal not written: {e}"))),
                }
            }
        }
    }

    /// Stops the workers and waits for them.
    pub fn close(self) {
        self.loader.stop();
        if let Some(predictor) = self.predictor {
            predictor.stop();
        }
    }

    /// Puts a tub's deletions where donkeycar reads them, after each change to the journal;
    /// the journal keeps the change either way, so a failure here is a warning.
    fn sync_tub(&self) {
        if let Err(e) = crate::recording::tub_write::sync_deletions(&self.session, &self.journal) {
            self.tell(Notice::error(format!(
                "saved in the journal, but donkeycar will not see the deletions: {e}"
            )));
        }
    }

    fn tell(&self, notice: Notice) {
        self.events.send(Event::Notice(notice));
    }

    fn publish(&self, message: String) {
        self.sync_tub();
        let update = JournalUpdate {
            view: EffectiveView::with_journal(&self.session, &self.journal),
            undo: self.journal.undoable().map(ToString::to_string),
            redo: self.journal.redoable().map(ToString::to_string),
            message,
        };
        self.events.send(Event::Review(ReviewEvent::Journal(Box::new(update))));
    }
}

//! The "workspace" thread: every read of the workspace folder that a screen waits for (session
//! lists, the history, the train screen's setup, opening a session for review) happens here, so
//! the loop thread never blocks on a disk; each answer comes back as a workspace event.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::mpsc::{Sender, channel};
use std::thread::JoinHandle;

use crate::recording::reader::Session;
use crate::tui::event::{Event, EventSender, WorkspaceEvent};

/// Past incidents the drive screen's map and practice are given.
const PAST_INCIDENTS: usize = 50;

/// What to read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ReadRequest {
    /// The sessions, for the picker.
    Sessions,
    /// The history's iterations table.
    History,
    /// The sessions and this model's last evaluation, for the train screen.
    TrainSetup {
        /// The loaded model, if any.
        model: Option<String>,
    },
    /// The latest evaluations' incidents on a track, for the track map and practice.
    PastIncidents {
        /// The track's name.
        track: String,
    },
    /// A session to review, at a frame.
    OpenSession {
        /// Its folder.
        path: PathBuf,
        /// The frame to start on.
        frame: usize,
    },
}

/// Handle to the thread; dropping it ends the thread after the read in progress.
#[derive(Debug)]
pub struct WorkspaceReader {
    tx: Option<Sender<ReadRequest>>,
    handle: Option<JoinHandle<()>>,
}

impl WorkspaceReader {
    /// Starts the thread over `workspace`.
    pub fn spawn(workspace: PathBuf, events: EventSender) -> std::io::Result<Self> {
        let (tx, rx) = channel::<ReadRequest>();
        let handle = std::thread::Builder::new().name("workspace".into()).spawn(move || {
            for request in rx {
                if !events.send(Event::Workspace(read(&workspace, request))) {
                    return;
                }
            }
        })?;
        Ok(Self { tx: Some(tx), handle: Some(handle) })
    }

    /// Queues a read.
    pub fn request(&self, request: ReadRequest) {
        if let Some(tx) = &self.tx {
            let _ = tx.send(request);
        }
    }
}

impl Drop for WorkspaceReader {
    fn drop(&mut self) {
        self.tx = None;
        if let Some(handle) = self.handle.take() {
            let _ = handle.join();
        }
    }
}

fn read(workspace: &std::path::Path, request: ReadRequest) -> WorkspaceEvent {
    match request {
        ReadRequest::Sessions => WorkspaceEvent::Sessions(crate::workspace::sessions(workspace)),
        ReadRequest::History => {
            let (entries, warnings) = crate::eval::history::read(workspace);
            WorkspaceEvent::History { rows: crate::eval::history::iterations(&entries), warnings }
        }
        ReadRequest::TrainSetup { model } => WorkspaceEvent::TrainSetup {
            previous_eval: model
                .and_then(|m| crate::eval::history::last_eval_of(workspace, &m))
                .map(Box::new),
            sessions: crate::workspace::sessions(workspace),
        },
        ReadRequest::PastIncidents { track } => {
            let (entries, _) = crate::eval::history::read(workspace);
            let incidents = crate::eval::history::past_incidents(&entries, &track, PAST_INCIDENTS);
            WorkspaceEvent::PastIncidents { track, incidents }
        }
        ReadRequest::OpenSession { path, frame } => match Session::open(&path) {
            Ok(session) if session.frames.is_empty() => {
                WorkspaceEvent::SessionFailed { reason: "the session has no frames".into(), path }
            }
            Ok(session) => WorkspaceEvent::SessionOpened { session: Arc::new(session), frame },
            Err(e) => {
                WorkspaceEvent::SessionFailed { path, reason: crate::errors::one_line(&e.into()) }
            }
        },
    }
}

//! What the loop does for the screens: every side effect an [`update`](super::App::update)
//! asks for, executed by the loop in [`session`](super::session) as soon as the update returns.

use std::path::PathBuf;
use std::sync::Arc;

use super::recording_setup::RecordingSetup;
use super::review::ReviewCommand;
use super::training::TrainRequest;
use crate::eval::EvalReport;
use crate::link::LinkCommand;
use crate::recording::RecordedFrame;
use crate::recording::edits::Edit;
use crate::recording::reader::Session;

/// One side effect.
#[derive(Debug, Clone)]
pub enum Command {
    /// Send to the simulator link.
    Link(LinkCommand),
    /// Start a new session in the workspace, with what is true as it starts.
    StartRecording(RecordingSetup),
    /// Hand a frame to the recorder.
    Record(Box<RecordedFrame>),
    /// Close the session cleanly.
    StopRecording,
    /// Append an edit to the session being recorded (discard, bookmark).
    Edit(Edit),
    /// List the workspace's sessions (answered with a `Sessions` workspace event).
    ListSessions,
    /// Open this session for review, at this frame (answered with `SessionOpened` or
    /// `SessionFailed`).
    OpenSession {
        /// The session folder.
        path: PathBuf,
        /// The frame to start on.
        frame: usize,
    },
    /// The review screen opened on this session: start its journal, frame loader and, with a
    /// model loaded, its predictor.
    StartReview(Arc<Session>),
    /// Do what the review screen asks.
    Review(ReviewCommand),
    /// The review screen closed: stop its workers.
    CloseReview,
    /// List the sessions and find this model's last evaluation, for the train screen
    /// (answered with a `TrainSetup` workspace event).
    OpenTrain {
        /// The loaded model's path.
        model: Option<String>,
    },
    /// Start the training worker.
    StartTraining(Box<TrainRequest>),
    /// Cancel the training run after its current batch.
    CancelTraining,
    /// Read the workspace history (answered with a `History` workspace event).
    LoadHistory,
    /// Read the latest evaluations' incidents on this track, for the map and practice.
    LoadPastIncidents(String),
    /// Evaluate this model as the previous one was (answered with `TrainUpdate::Compared`).
    Compare(PathBuf),
    /// Append an evaluation to the workspace history.
    RecordEval(Box<EvalReport>),
    /// Turn on key release reporting (kitty keyboard protocol).
    EnableKeyboardEnhancement,
}

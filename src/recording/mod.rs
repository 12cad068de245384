//! Session folders: the recording format, a crash-safe writer, a reader for every real Udacity
//! log, the non-destructive edit layer, and export.
//!
//! ```text
//! recordings/<session>/
//!   driving_log.csv   Udacity layout, no header: center,left,right,steering,throttle,brake,speed
//!   IMG/              center_/left_/right_YYYY_MM_DD_HH_MM_SS_mmm.jpg, the simulator's bytes
//!   frames.csv        pitwall's per-frame sidecar with a header (who drove, expert and model
//!                     commands, truth); row i describes driving_log.csv row i
//!   session.toml      simulator, track, speeds, driver, start time, rate (written once)
//!   edits.jsonl       append-only journal of review edits; data files are never rewritten
//!   recording.lock    present while a writer has the session open (or was killed with it)
//! ```
//!
//! A frame is committed by its `driving_log.csv` row, which is written last: images first,
//! then the sidecar row, then the log row. A reader therefore sees whole frames only, whatever
//! moment a crash picked.

pub mod clock;
mod editing;
pub mod edits;
pub mod export;
pub mod journal;
mod open;
pub mod reader;
mod repair;
pub mod schema;
mod session_files;
pub mod stats;
pub mod tub;
mod tub_export;
pub mod tub_write;
pub mod udacity_log;
pub mod view;
pub mod writer;

use std::path::{Path, PathBuf};

pub use edits::{Edit, FrameRange, Labels, Smoothing};
pub use journal::Journal;
pub use reader::{FrameEntry, ImageRef, Session, TimeSource};
pub use schema::{ControlMode, FrameRecord, SessionDriver, SessionInfo};
pub use view::EffectiveView;
pub use writer::{RecordedFrame, Recorder, RecorderEvent, RecorderStatus, SyncPolicy};

/// `driving_log.csv`.
pub const DRIVING_LOG: &str = "driving_log.csv";
/// `frames.csv`.
pub const FRAMES: &str = "frames.csv";
/// `session.toml`.
pub const SESSION: &str = "session.toml";
/// `edits.jsonl`.
pub const EDITS: &str = "edits.jsonl";
/// `IMG`.
pub const IMG: &str = "IMG";
/// `recording.lock`.
pub const LOCK: &str = "recording.lock";

/// What can go wrong with a session folder; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// A read or write failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The folder does not exist.
    #[error("{}: no such folder", path.display())]
    NoSuchFolder {
        /// The folder.
        path: PathBuf,
    },
    /// The folder has no `driving_log.csv`.
    #[error("{}: not a recording (no {DRIVING_LOG} in it)", path.display())]
    NotASession {
        /// The folder.
        path: PathBuf,
    },
    /// A file's contents are wrong; the message names the line or field.
    #[error("{}: {message}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong, and where.
        message: String,
    },
    /// Another live process is writing the session.
    #[error("{} is being recorded by process {pid}", path.display())]
    Busy {
        /// The folder.
        path: PathBuf,
        /// The writer's process id.
        pid: u32,
    },
    /// A new recording was asked for in a folder that already holds one.
    #[error("{} already holds a recording: resume it or choose another folder", path.display())]
    Exists {
        /// The folder.
        path: PathBuf,
    },
    /// An edit does not fit the session (range past the end, empty range, bad value).
    #[error("edit rejected: {0}")]
    BadEdit(String),
}

impl RecordingError {
    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| Self::Io { path, source }
    }
}

/// [`crate::files::write_atomic`], with the path in the error.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), RecordingError> {
    crate::files::write_atomic(path, bytes).map_err(RecordingError::io(path))
}

/// The name after the last `/` or `\`, so Windows paths resolve on Linux too.
pub fn basename(path: &str) -> &str {
    path.rsplit(['/', '\\']).next().unwrap_or(path)
}

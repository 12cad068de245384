//! The session writer: a named thread that appends frames to a session folder.
//!
//! Per frame, in this order: each camera's JPEG (new files, never overwriting), the
//! `frames.csv` row, then the `driving_log.csv` row, each with one unbuffered write, so the
//! frame is in the OS when the next one starts. A process killed at any instant leaves whole
//! frames plus at most a torn last line, which readers drop. A failed write (disk full,
//! permissions) truncates both files back to the last whole frame, removes that frame's images,
//! reports [`RecorderEvent::Failed`] and stops the recorder: what was written stays intact.

use std::path::{Path, PathBuf};
use std::sync::mpsc::{SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;

use super::reader::Session;
use super::repair;
use super::schema::{SessionInfo, frames_header};
pub use super::session_files::{
    EventSink, RecordedFrame, RecorderEvent, RecorderStatus, SYNC_EVERY, SyncPolicy,
};
use super::session_files::{SessionFiles, write_loop};
use super::{DRIVING_LOG, FRAMES, IMG, RecordingError, SESSION, write_atomic};

/// Frames queued for the writer before [`Recorder::submit`] waits (3.2 s at 10 Hz).
pub const QUEUE_FRAMES: usize = 32;

/// The writer stopped (after an error, or it was closed); the frame was not recorded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("the recorder has stopped")]
pub struct Stopped;

/// A recording in progress.
#[derive(Debug)]
pub struct Recorder {
    dir: PathBuf,
    tx: Option<SyncSender<RecordedFrame>>,
    worker: Option<JoinHandle<Result<RecorderStatus, RecordingError>>>,
}

impl Recorder {
    /// Starts a new session in `dir` (created if missing; it must not hold a recording), synced
    /// as [`SyncPolicy::default`] says.
    pub fn create(
        dir: impl AsRef<Path>,
        info: &SessionInfo,
        sink: EventSink,
    ) -> Result<Self, RecordingError> {
        Self::create_synced(dir, info, sink, SyncPolicy::default())
    }

    /// [`Recorder::create`], synced as `sync` says.
    pub fn create_synced(
        dir: impl AsRef<Path>,
        info: &SessionInfo,
        sink: EventSink,
        sync: SyncPolicy,
    ) -> Result<Self, RecordingError> {
        let dir = dir.as_ref().to_owned();
        if dir.join(DRIVING_LOG).exists() {
            return Err(RecordingError::Exists { path: dir });
        }
        std::fs::create_dir_all(dir.join(IMG)).map_err(RecordingError::io(dir.join(IMG)))?;
        let toml = toml::to_string(info).map_err(|e| RecordingError::Invalid {
            path: dir.join(SESSION),
            message: e.to_string(),
        })?;
        write_atomic(&dir.join(SESSION), toml.as_bytes())?;
        repair::write_lock(&dir)?;
        write_atomic(&dir.join(FRAMES), frames_header().as_bytes())?;
        let files = SessionFiles::open(&dir, info.started_unix_ms, 0, 0.0, sync)?;
        Self::spawn(dir, files, sink)
    }

    /// Continues the session in `dir` after its last whole frame. A torn tail left by a killed
    /// writer is cut off first; a session still held by a live writer is refused.
    pub fn resume(dir: impl AsRef<Path>, sink: EventSink) -> Result<Self, RecordingError> {
        Self::resume_synced(dir, sink, SyncPolicy::default())
    }

    /// [`Recorder::resume`], synced as `sync` says.
    pub fn resume_synced(
        dir: impl AsRef<Path>,
        sink: EventSink,
        sync: SyncPolicy,
    ) -> Result<Self, RecordingError> {
        let dir = dir.as_ref().to_owned();
        let session = Session::open(&dir)?;
        let Some(info) = &session.info else {
            return Err(RecordingError::Invalid {
                path: dir.join(SESSION),
                message: "missing: only pitwall sessions can be resumed".into(),
            });
        };
        if let Some(lock) = &session.lock
            && lock.pid != std::process::id()
            && lock.writer_alive() == Some(true)
        {
            return Err(RecordingError::Busy { path: dir, pid: lock.pid });
        }
        let rows = repair::cut_to_whole_frames(&dir)?;
        repair::remove_torn_images(&dir, &session.frames[..rows.min(session.frames.len())])?;
        repair::upgrade_sidecar(&dir)?;
        let rate_hz = info.frame_rate_hz.unwrap_or(super::reader::ASSUMED_RATE_HZ);
        let period = 1.0 / rate_hz.max(1e-3);
        let last = rows.checked_sub(1).and_then(|i| session.frames.get(i));
        let last_t = last.map_or(-period, |f| f.t);
        repair::write_lock(&dir)?;
        let mut files =
            SessionFiles::open(&dir, info.started_unix_ms, rows as u64, last_t + period, sync)?;
        // The resumed drive starts a lap of its own; lap numbers carry on from the last one.
        files.lap_offset = last.and_then(|f| f.record.as_ref()?.lap).map_or(0, |lap| lap + 1);
        Self::spawn(dir, files, sink)
    }

    fn spawn(dir: PathBuf, files: SessionFiles, sink: EventSink) -> Result<Self, RecordingError> {
        let (tx, rx) = sync_channel(QUEUE_FRAMES);
        let worker = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || write_loop(files, &rx, sink))
            .map_err(RecordingError::io(&dir))?;
        Ok(Self { dir, tx: Some(tx), worker: Some(worker) })
    }

    /// The session folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Queues a frame, waiting while the queue is full (headless recording).
    pub fn submit(&self, frame: RecordedFrame) -> Result<(), Stopped> {
        self.tx.as_ref().ok_or(Stopped)?.send(frame).map_err(|_| Stopped)
    }

    /// Queues a frame without waiting (live driving): `Ok(false)` when the queue is full and
    /// the frame was dropped.
    pub fn try_submit(&self, frame: RecordedFrame) -> Result<bool, Stopped> {
        match self.tx.as_ref().ok_or(Stopped)?.try_send(frame) {
            Ok(()) => Ok(true),
            Err(TrySendError::Full(_)) => Ok(false),
            Err(TrySendError::Disconnected(_)) => Err(Stopped),
        }
    }

    /// Writes what is queued, syncs the files, removes the lock and reports the totals, or the
    /// error that stopped the writer.
    pub fn finish(mut self) -> Result<RecorderStatus, RecordingError> {
        self.close()
    }

    fn close(&mut self) -> Result<RecorderStatus, RecordingError> {
        self.tx = None;
        let Some(worker) = self.worker.take() else { return Ok(RecorderStatus::default()) };
        worker.join().unwrap_or_else(|_| {
            Err(RecordingError::Invalid {
                path: self.dir.clone(),
                message: "the recorder thread panicked; the session is kept as written".into(),
            })
        })
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        // Dropped without finish (an early return, a panic unwinding): still close cleanly.
        let _ = self.close();
    }
}

//! The "train" thread: runs the training job on the chosen sessions (the same job as `pitwall
//! train`, keeping a checkpoint beside the model while it runs), reporting every step into the
//! event channel as [`TrainUpdate`]s. Errors are reported as data; the thread never takes the UI
//! down.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::thread::JoinHandle;

use super::state::{TrainRequest, TrainUpdate};
use crate::jobs::training::{self, Progress, TrainJob};
use crate::train::{DatasetConfig, TrainConfig};
use crate::tui::event::{Event, EventSender};

/// A running worker: its thread and its cancel flag.
#[derive(Debug)]
pub struct TrainWorker {
    handle: JoinHandle<()>,
    cancel: Arc<AtomicBool>,
}

impl TrainWorker {
    /// Starts training `request` into `out`; a finished run is recorded in the history of
    /// `workspace`, when one is given.
    pub fn spawn(
        request: TrainRequest,
        out: PathBuf,
        workspace: Option<PathBuf>,
        events: EventSender,
    ) -> std::io::Result<Self> {
        let cancel = Arc::new(AtomicBool::new(false));
        let flag = cancel.clone();
        let handle = std::thread::Builder::new().name("train".into()).spawn(move || {
            let update = match run(&request, &out, workspace.as_deref(), &flag, &events) {
                Ok(update) => update,
                Err(e) => TrainUpdate::Failed(crate::errors::one_line(&e)),
            };
            events.send(Event::Training(update));
        })?;
        Ok(Self { handle, cancel })
    }

    /// Asks the run to stop after the batch in progress.
    pub fn cancel(&self) {
        self.cancel.store(true, std::sync::atomic::Ordering::SeqCst);
    }

    /// Cancels and waits for the thread (at most one batch).
    pub fn stop(self) {
        self.cancel();
        let _ = self.handle.join();
    }
}

fn run(
    request: &TrainRequest,
    out: &Path,
    workspace: Option<&Path>,
    cancel: &AtomicBool,
    events: &EventSender,
) -> anyhow::Result<TrainUpdate> {
    let job = TrainJob {
        sessions: request.sessions.clone(),
        init: request.init.clone(),
        dataset: DatasetConfig::default(),
        train: TrainConfig {
            stage: request.stage,
            epochs: request.epochs,
            checkpoint: Some(crate::train::checkpoint::default_path(out)),
            ..TrainConfig::default()
        },
        out: out.to_owned(),
        history: workspace.map(Path::to_owned),
    };
    let report = training::run(&job, cancel, |progress| {
        let update = match progress {
            Progress::Loaded { train, val, skipped, seconds } => {
                TrainUpdate::Loaded { train, val, skipped: skipped.len(), seconds }
            }
            Progress::Trainer(e) => TrainUpdate::Progress(e),
        };
        events.send(Event::Training(update));
    })?;
    Ok(TrainUpdate::Finished { path: out.to_owned(), report: Box::new(report) })
}

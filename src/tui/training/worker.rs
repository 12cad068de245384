//! The "train" thread: opens the chosen sessions, decodes the data set, trains, writes the model
//! (and keeps a checkpoint beside it while it runs), reporting every step into the event channel
//! as [`TrainUpdate`]s. Errors are reported as data; the thread never takes the UI down.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::thread::JoinHandle;
use std::time::Instant;

use anyhow::Context as _;

use super::state::{TrainRequest, TrainUpdate};
use crate::model::{Model, PreprocessSpec};
use crate::recording::Session;
use crate::recording::clock::{self, Civil};
use crate::train::{Dataset, DatasetConfig, TrainConfig, train};
use crate::tui::event::{Event, EventSender};

/// A running worker: its thread and its cancel flag.
#[derive(Debug)]
pub struct TrainWorker {
    handle: JoinHandle<()>,
    cancel: Arc<AtomicBool>,
}

/// Where a run started now writes its model: `WORKSPACE/models/model-STAMP.safetensors`.
pub fn model_path(workspace: &Path) -> PathBuf {
    let stamp = Civil::from_unix_ms(clock::now_unix_ms()).rfc3339().replace(':', "-");
    workspace.join("models").join(format!("model-{stamp}.safetensors"))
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
                Err(e) => TrainUpdate::Failed(crate::cli::one_line(&e)),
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
    let init = request.init.as_deref().map(Model::load).transpose()?;
    let sessions = request.sessions.iter().map(Session::open).collect::<Result<Vec<_>, _>>()?;
    let spec = init.as_ref().map_or_else(PreprocessSpec::default, |m| m.meta.preprocess);
    let loading = Instant::now();
    let data = Dataset::build(&sessions, &DatasetConfig::default(), spec);
    events.send(Event::Training(TrainUpdate::Loaded {
        train: data.train.len(),
        val: data.val.len(),
        skipped: data.skipped.len(),
        seconds: loading.elapsed().as_secs_f64(),
    }));
    if data.train.is_empty() {
        anyhow::bail!("no usable frames in the {} chosen session(s)", sessions.len());
    }
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let config = TrainConfig {
        stage: request.stage,
        epochs: request.epochs,
        checkpoint: Some(crate::train::checkpoint::default_path(out)),
        ..TrainConfig::default()
    };
    let (model, report) = train(init.as_ref(), &data, &config, cancel, |e| {
        events.send(Event::Training(TrainUpdate::Progress(e)));
    })?;
    if report.stages.iter().all(|s| s.epochs.is_empty()) {
        anyhow::bail!("cancelled before the first epoch ended: no model written");
    }
    model.save(out)?;
    if let Some(workspace) = workspace {
        let laps = crate::eval::history::laps_of(&sessions);
        crate::eval::history::record_training(workspace, out, laps, &report).with_context(
            || format!("{} written, but not recorded in the workspace history", out.display()),
        )?;
    }
    Ok(TrainUpdate::Finished { path: out.to_owned(), report: Box::new(report) })
}

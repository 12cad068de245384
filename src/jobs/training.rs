//! One training run, as `pitwall train`, the study's cells and the train screen all start it:
//! open the sessions, decode the data set, train, write the model (and the final epoch's, when
//! asked), and append the run to the workspace history. Progress leaves as [`Progress`]; the
//! CLI prints it, the TUI shows it.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use anyhow::{Context as _, bail};

use crate::eval::history;
use crate::model::Model;
use crate::model::preprocess::PreprocessSpec;
use crate::recording::Session;
use crate::train::dataset::Limit;
use crate::train::{Dataset, DatasetConfig, TrainConfig, TrainEvent, TrainReport, train};

/// What to train on and where the model goes.
#[derive(Debug, Clone)]
pub struct TrainJob {
    /// The session folders.
    pub sessions: Vec<PathBuf>,
    /// A model to start from (its preprocessing is kept).
    pub init: Option<PathBuf>,
    /// How the data set is built.
    pub dataset: DatasetConfig,
    /// How the network is trained (its checkpoint and final-epoch paths included).
    pub train: TrainConfig,
    /// The model file to write.
    pub out: PathBuf,
    /// The workspace whose history the run is appended to (none: not recorded).
    pub history: Option<PathBuf>,
}

/// How a run is going.
#[derive(Debug)]
pub enum Progress<'a> {
    /// The data set is decoded.
    Loaded {
        /// Training samples.
        train: usize,
        /// Validation samples.
        val: usize,
        /// Why each skipped image was skipped.
        skipped: &'a [String],
        /// Seconds it took.
        seconds: f64,
    },
    /// From the trainer.
    Trainer(TrainEvent),
}

/// Runs `job` until it ends or `cancel` is set (the best weights so far are then written);
/// returns what the run did.
pub fn run(
    job: &TrainJob,
    cancel: &AtomicBool,
    mut progress: impl FnMut(Progress<'_>) + Send,
) -> anyhow::Result<TrainReport> {
    let init = job.init.as_deref().map(Model::load).transpose()?;
    let sessions = job.sessions.iter().map(Session::open).collect::<Result<Vec<_>, _>>()?;
    let spec = init.as_ref().map_or_else(|| frame_spec(&sessions), |m| m.meta.preprocess);
    let loading = Instant::now();
    let data = Dataset::build(&sessions, &job.dataset, spec);
    progress(Progress::Loaded {
        train: data.train.len(),
        val: data.val.len(),
        skipped: &data.skipped,
        seconds: loading.elapsed().as_secs_f64(),
    });
    if data.train.is_empty() {
        bail!("no usable frames in {} session(s)", sessions.len());
    }
    let outputs: Vec<&Path> = std::iter::once(job.out.as_path())
        .chain(job.train.checkpoint.as_deref())
        .chain(job.train.last_epoch.as_deref())
        .collect();
    for file in outputs {
        create_folder_of(file)?;
    }
    let (model, report) =
        train(init.as_ref(), &data, &job.train, cancel, |e| progress(Progress::Trainer(e)))?;
    if report.stages.iter().all(|s| s.epochs.is_empty()) {
        bail!("cancelled before the first epoch ended: no model written");
    }
    model.save(&job.out)?;
    if let Some(workspace) = &job.history {
        let laps = laps_trained_on(&sessions, job.dataset.limit);
        // The final epoch's model is a model of the same run and data.
        for model in std::iter::once(&job.out).chain(&job.train.last_epoch) {
            history::record_training(workspace, model, laps, &report).with_context(|| {
                format!(
                    "{} written, but not recorded in {}",
                    model.display(),
                    workspace.join(history::HISTORY).display()
                )
            })?;
        }
    }
    Ok(report)
}

/// A new model's frame size and crop, from the first readable center image of the sessions
/// ([`PreprocessSpec::for_frame`]): a donkeycar tub's 160 x 120 gets its own crop. Frames of
/// another size in the other sessions are then skipped, each named.
fn frame_spec(sessions: &[Session]) -> PreprocessSpec {
    sessions
        .iter()
        .flat_map(|s| s.frames.iter().filter_map(|f| f.images[0].as_ref()))
        .take(16)
        .find_map(|image| image::image_dimensions(&image.path).ok())
        .map(|(w, h)| PreprocessSpec::for_frame(w, h))
        .filter(|spec| spec.validate().is_ok())
        .unwrap_or_default()
}

/// The laps of expert driving the data came from, for the history: every lap driven, or with
/// a lap limit at most that many per session; a frame limit is part of a lap, not a count.
fn laps_trained_on(sessions: &[Session], limit: Option<Limit>) -> Option<u32> {
    match limit {
        Some(Limit::Laps(n)) => sessions
            .iter()
            .map(|s| Some(crate::recording::stats::SessionStats::of(s).laps_driven?.min(n)))
            .sum(),
        Some(Limit::Frames(_)) => None,
        None => history::laps_of(sessions),
    }
}

/// The model, its checkpoint and its final epoch may go to a folder not made yet (`models/`).
fn create_folder_of(file: &Path) -> anyhow::Result<()> {
    if let Some(dir) = file.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create {} for {}", dir.display(), file.display()))?;
    }
    Ok(())
}

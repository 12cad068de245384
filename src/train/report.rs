//! What training reports: an event per batch and per epoch while it runs, and per stage and
//! per run at the end (the `--json` summary, and what a checkpoint carries of the run so far).

use crate::model::pilotnet::HeadKind;

/// Progress reports.
#[derive(Debug, Clone, PartialEq)]
pub enum TrainEvent {
    /// A stage starts (or resumes).
    StageStarted {
        /// Its head.
        head: HeadKind,
        /// Validation loss of predicting the training labels' mean: the line to beat.
        baseline_val_loss: Option<f64>,
    },
    /// A batch was trained.
    Batch {
        /// The head being trained.
        head: HeadKind,
        /// Epoch, from 1.
        epoch: u32,
        /// Batch, from 1.
        batch: usize,
        /// Batches per epoch.
        batches: usize,
        /// Its loss.
        loss: f64,
    },
    /// An epoch ended.
    Epoch(EpochReport),
}

/// One epoch's numbers.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpochReport {
    /// The head trained.
    pub head: HeadKind,
    /// Epoch, from 1.
    pub epoch: u32,
    /// Mean training loss (MSE, augmented samples, dropout on).
    pub train_loss: f64,
    /// Validation loss (MSE, center camera, no augmentation); `None` without validation data.
    pub val_loss: Option<f64>,
    /// Training samples per second in this epoch.
    pub samples_per_s: f64,
    /// Whether this is the best epoch so far.
    pub best: bool,
}

/// What a stage did.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StageReport {
    /// The head trained.
    pub head: HeadKind,
    /// Every epoch.
    pub epochs: Vec<EpochReport>,
    /// The epoch whose weights were kept.
    pub best_epoch: u32,
    /// Its validation loss (its training loss without validation data).
    pub best_loss: f64,
    /// Validation loss of always predicting the training labels' mean.
    pub baseline_val_loss: Option<f64>,
}

/// What a run did.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrainReport {
    /// Each stage run.
    pub stages: Vec<StageReport>,
    /// Training samples.
    pub train_samples: usize,
    /// Validation samples.
    pub val_samples: usize,
    /// Per session: its revision, frames used and validation split.
    #[serde(default)]
    pub sessions: Vec<crate::train::dataset::SessionUse>,
    /// The run was cancelled (the best weights so far were kept).
    pub cancelled: bool,
}

//! What the train screen shows: the sessions to choose from, the run's settings, and the run
//! itself as its worker reports it (loss curves per stage, progress, best epoch, the result).
//! Pure data; [`super::handlers`] changes it, [`crate::tui::screens::train`] draws it.

use std::path::PathBuf;

use crate::eval::EvalReport;
use crate::model::HeadKind;
use crate::train::{Stage, TrainEvent, TrainReport};
use crate::workspace::SessionSummary;

/// What the loop's worker is asked to train.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainRequest {
    /// Session folders.
    pub sessions: Vec<PathBuf>,
    /// Stages.
    pub stage: Stage,
    /// Epochs per stage.
    pub epochs: u32,
    /// The model to start from (stage 2 on its backbone).
    pub init: Option<PathBuf>,
}

/// What the worker reports.
#[derive(Debug, Clone, PartialEq)]
pub enum TrainUpdate {
    /// The data set is decoded.
    Loaded {
        /// Training samples.
        train: usize,
        /// Validation samples.
        val: usize,
        /// Images that could not be read.
        skipped: usize,
        /// Seconds it took.
        seconds: f64,
    },
    /// From the trainer.
    Progress(TrainEvent),
    /// The model file is written (also after a cancel, with the best weights so far).
    Finished {
        /// The model file.
        path: PathBuf,
        /// What the run did.
        report: Box<TrainReport>,
    },
    /// The run failed; nothing was written.
    Failed(String),
    /// The new model's evaluation beside the previous one's, or why it could not run.
    Compared(Result<Box<EvalReport>, String>),
}

/// A run's phase.
#[derive(Debug, Clone, PartialEq)]
pub enum Phase {
    /// Reading and decoding the sessions.
    Loading,
    /// Training.
    Training,
    /// Cancel asked; waiting for the batch to end.
    Cancelling,
    /// Done: the model is at `path`.
    Finished {
        /// The model file.
        path: PathBuf,
        /// Whether it was cancelled before the last epoch.
        cancelled: bool,
    },
    /// Failed with this message.
    Failed(String),
}

/// One stage's loss curves: x is epochs (fractional for batches), y the MSE.
#[derive(Debug, Clone, PartialEq)]
pub struct Curves {
    /// The head.
    pub head: HeadKind,
    /// Batch losses of the epoch in progress, at `epoch - 1 + batch / batches`.
    pub batches: Vec<(f64, f64)>,
    /// Mean training loss per epoch.
    pub train: Vec<(f64, f64)>,
    /// Validation loss per epoch.
    pub val: Vec<(f64, f64)>,
    /// Validation loss of predicting the training mean (a flat line to beat).
    pub baseline: Option<f64>,
    /// The best epoch and its loss.
    pub best: Option<(u32, f64)>,
}

/// Epochs done once `batch` of `batches` of `epoch` (from 1) is: the x of the loss charts.
fn epochs_done(epoch: u32, batch: usize, batches: usize) -> f64 {
    f64::from(epoch.saturating_sub(1)) + batch as f64 / batches.max(1) as f64
}

/// A run, in progress or done.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainRun {
    /// What was asked.
    pub request: TrainRequest,
    /// Where it is.
    pub phase: Phase,
    /// Samples in the data set (train, validation), once loaded.
    pub samples: Option<(usize, usize)>,
    /// One entry per stage started.
    pub curves: Vec<Curves>,
    /// The latest batch: head, epoch, batch, batches.
    pub at: Option<(HeadKind, u32, usize, usize)>,
    /// Samples per second of the last epoch.
    pub samples_per_s: Option<f64>,
    /// When it started (app time).
    pub started_t: f64,
    /// When training proper started (after loading).
    pub training_t: Option<f64>,
}

impl TrainRun {
    /// A run just asked for.
    pub fn new(request: TrainRequest, t: f64) -> Self {
        Self {
            request,
            phase: Phase::Loading,
            samples: None,
            curves: Vec::new(),
            at: None,
            samples_per_s: None,
            started_t: t,
            training_t: None,
        }
    }

    /// Whether the worker is still busy.
    pub fn running(&self) -> bool {
        matches!(self.phase, Phase::Loading | Phase::Training | Phase::Cancelling)
    }

    /// Stages in this run.
    pub fn heads(&self) -> &'static [HeadKind] {
        match self.request.stage {
            Stage::Steering => &[HeadKind::Steering],
            Stage::Throttle => &[HeadKind::Throttle],
            Stage::Both => &[HeadKind::Steering, HeadKind::Throttle],
        }
    }

    /// Share of all epochs of all stages done, 0..1.
    pub fn fraction_done(&self) -> f64 {
        let total = self.heads().len() as f64 * f64::from(self.request.epochs.max(1));
        let Some((head, epoch, batch, batches)) = self.at else { return 0.0 };
        let stage = self.heads().iter().position(|h| *h == head).unwrap_or(0) as f64;
        let within = epochs_done(epoch, batch, batches);
        ((stage * f64::from(self.request.epochs) + within) / total).clamp(0.0, 1.0)
    }

    /// Seconds left at the pace so far.
    pub fn eta_s(&self, now: f64) -> Option<f64> {
        let done = self.fraction_done();
        let since = now - self.training_t?;
        (done > 0.0 && self.running()).then(|| since * (1.0 - done) / done)
    }

    fn curves_of(&mut self, head: HeadKind) -> &mut Curves {
        if let Some(i) = self.curves.iter().position(|c| c.head == head) {
            return &mut self.curves[i];
        }
        self.curves.push(Curves {
            head,
            batches: Vec::new(),
            train: Vec::new(),
            val: Vec::new(),
            baseline: None,
            best: None,
        });
        self.curves.last_mut().expect("just pushed")
    }

    /// Takes in one trainer event.
    pub fn progress(&mut self, event: &TrainEvent) {
        match event {
            TrainEvent::StageStarted { head, baseline_val_loss } => {
                self.curves_of(*head).baseline = *baseline_val_loss;
            }
            TrainEvent::Batch { head, epoch, batch, batches, loss } => {
                self.at = Some((*head, *epoch, *batch, *batches));
                let x = epochs_done(*epoch, *batch, *batches);
                let curves = self.curves_of(*head);
                if *batch == 1 {
                    curves.batches.clear();
                }
                curves.batches.push((x, *loss));
            }
            TrainEvent::Epoch(e) => {
                self.samples_per_s = Some(e.samples_per_s);
                let x = f64::from(e.epoch);
                let curves = self.curves_of(e.head);
                curves.train.push((x, e.train_loss));
                if let Some(v) = e.val_loss {
                    curves.val.push((x, v));
                }
                if e.best {
                    curves.best = Some((e.epoch, e.val_loss.unwrap_or(e.train_loss)));
                }
            }
        }
    }
}

/// The new model's evaluation beside the previous one.
#[derive(Debug, Clone, PartialEq)]
pub enum Comparison {
    /// Running.
    Running,
    /// Done.
    Done(Box<EvalReport>),
    /// Failed with this message.
    Failed(String),
}

/// The train screen's state, kept while other screens show: choices, the previous model's last
/// evaluation, and the run.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainScreen {
    /// The workspace's sessions, newest first.
    pub sessions: Vec<SessionSummary>,
    /// The workspace thread is reading the sessions (the screen just opened).
    pub reading: bool,
    /// Which are chosen.
    pub chosen: Vec<bool>,
    /// The highlighted one.
    pub cursor: usize,
    /// Stages to run.
    pub stage: Stage,
    /// Epochs per stage.
    pub epochs: u32,
    /// The last evaluation of the model loaded when the screen opened.
    pub previous_eval: Option<EvalReport>,
    /// The current or last run.
    pub run: Option<TrainRun>,
    /// The last run's model evaluated as the previous one was.
    pub comparison: Option<Comparison>,
}

/// Epochs a run starts with, and the step of more/fewer.
pub const DEFAULT_EPOCHS: u32 = 10;

impl Default for TrainScreen {
    fn default() -> Self {
        Self {
            sessions: Vec::new(),
            reading: false,
            chosen: Vec::new(),
            cursor: 0,
            stage: Stage::Steering,
            epochs: DEFAULT_EPOCHS,
            previous_eval: None,
            run: None,
            comparison: None,
        }
    }
}

impl TrainScreen {
    /// Lists `sessions`, keeping the choices of those still there; the newest is chosen when
    /// nothing was.
    pub fn set_sessions(&mut self, sessions: Vec<SessionSummary>) {
        self.reading = false;
        let chosen: Vec<bool> = sessions
            .iter()
            .map(|s| {
                self.sessions.iter().zip(&self.chosen).any(|(old, c)| *c && old.path == s.path)
            })
            .collect();
        self.chosen = chosen;
        if !self.chosen.contains(&true)
            && let Some(first) = self.chosen.first_mut()
        {
            *first = true;
        }
        self.sessions = sessions;
        self.cursor = self.cursor.min(self.sessions.len().saturating_sub(1));
    }

    /// The chosen sessions' folders.
    pub fn chosen_paths(&self) -> Vec<PathBuf> {
        self.sessions
            .iter()
            .zip(&self.chosen)
            .filter(|(_, c)| **c)
            .map(|(s, _)| s.path.clone())
            .collect()
    }
}

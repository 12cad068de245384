//! One training loop for both stages of the method. Stage 1 trains the backbone and the
//! steering head on steering labels. Stage 2 keeps the backbone frozen (its features are
//! detached, so it gets no gradient and no optimizer state) and trains only the throttle head on
//! throttle labels. Both heads live on the one backbone, so the result is already the merged
//! two-head model. MSE, Adam, learning rate 1e-4, batch 100 by default.
//!
//! Each stage keeps the weights of its best validation epoch. Cancelling (at any batch) ends
//! the run with the best weights so far. Runs with the same seed and data give the same losses.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use candle_core::{Tensor, Var};
use candle_nn::{AdamW, Optimizer, ParamsAdamW, VarMap};

use super::augment::Augment;
use super::dataset::{Dataset, Sample};
use crate::model::file::{HeadState, Model, ModelError, ModelMeta, SessionRef, TrainingInfo};
use crate::model::pilotnet::{HeadKind, PilotNet, dropout_mask};
use crate::model::preprocess::batch_tensor;
use crate::sim::rng::SplitMix64;

/// Which heads to train.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// Stage 1: backbone and steering head.
    Steering,
    /// Stage 2 only: the throttle head on a frozen backbone (needs a trained model to start).
    Throttle,
    /// Stage 1 then stage 2.
    Both,
}

/// Training settings.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainConfig {
    /// The stages.
    pub stage: Stage,
    /// Epochs per stage.
    pub epochs: u32,
    /// Batch size.
    pub batch: usize,
    /// Adam learning rate.
    pub lr: f64,
    /// Seed of initialisation, shuffling, dropout and augmentation.
    pub seed: u64,
    /// Augmentation of training samples.
    pub augment: Augment,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            stage: Stage::Steering,
            epochs: 10,
            batch: 100,
            lr: 1e-4,
            seed: 1,
            augment: Augment::default(),
        }
    }
}

/// Progress reports.
#[derive(Debug, Clone, PartialEq)]
pub enum TrainEvent {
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
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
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
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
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
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TrainReport {
    /// Each stage run.
    pub stages: Vec<StageReport>,
    /// Training samples.
    pub train_samples: usize,
    /// Validation samples.
    pub val_samples: usize,
    /// The run was cancelled (the best weights so far were kept).
    pub cancelled: bool,
}

/// Trains on `data` from `start` (or from seeded weights), reporting to `progress`.
pub fn train(
    start: Option<&Model>,
    data: &Dataset,
    config: &TrainConfig,
    cancel: &AtomicBool,
    mut progress: impl FnMut(TrainEvent),
) -> Result<(Model, TrainReport), ModelError> {
    let (varmap, net) = PilotNet::seeded(config.seed)?;
    let mut meta = match start {
        Some(model) => {
            load_into(&varmap, model.tensors())?;
            model.meta.clone()
        }
        None => ModelMeta::untrained(),
    };
    let heads: &[HeadKind] = match config.stage {
        Stage::Steering => &[HeadKind::Steering],
        Stage::Throttle => &[HeadKind::Throttle],
        Stage::Both => &[HeadKind::Steering, HeadKind::Throttle],
    };
    let mut report = TrainReport {
        stages: Vec::new(),
        train_samples: data.train.len(),
        val_samples: data.val.len(),
        cancelled: false,
    };
    for &head in heads {
        let stage = run_stage(&varmap, &net, head, data, config, cancel, &mut progress)?;
        let state = HeadState {
            trained: true,
            epochs: stage.epochs.len() as u32,
            train_loss: stage.epochs.last().map(|e| e.train_loss),
            val_loss: stage
                .epochs
                .iter()
                .find(|e| e.epoch == stage.best_epoch)
                .and_then(|e| e.val_loss),
        };
        match head {
            HeadKind::Steering => meta.heads.steering = state,
            HeadKind::Throttle => meta.heads.throttle = state,
        }
        report.stages.push(stage);
        if cancel.load(Ordering::SeqCst) {
            report.cancelled = true;
            break;
        }
    }
    meta.created_at = crate::recording::clock::now_rfc3339();
    meta.pitwall_version = env!("CARGO_PKG_VERSION").into();
    meta.training = Some(TrainingInfo {
        sessions: data
            .sessions
            .iter()
            .map(|s| SessionRef {
                path: s.path.display().to_string(),
                revision: s.revision,
                frames: s.frames,
            })
            .collect(),
        seed: config.seed,
        batch_size: config.batch,
        learning_rate: config.lr,
        settings: [("augment".to_owned(), format!("{:?}", config.augment))].into(),
    });
    Ok((Model::from_varmap(&varmap, meta)?, report))
}

fn vars_of(varmap: &VarMap, head: HeadKind) -> Vec<(String, Var)> {
    let data = varmap.data().lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let mut vars: Vec<(String, Var)> = data
        .iter()
        .filter(|(name, _)| match head {
            HeadKind::Steering => name.starts_with("backbone.") || name.starts_with("steering."),
            HeadKind::Throttle => name.starts_with("throttle."),
        })
        .map(|(n, v)| (n.clone(), v.clone()))
        .collect();
    // A fixed order, so the optimizer (and so the run) is the same every time.
    vars.sort_by(|a, b| a.0.cmp(&b.0));
    vars
}

fn load_into(varmap: &VarMap, tensors: &HashMap<String, Tensor>) -> Result<(), ModelError> {
    let data = varmap.data().lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    for (name, var) in data.iter() {
        if let Some(t) = tensors.get(name) {
            var.set(t)?;
        }
    }
    Ok(())
}

fn label(s: &Sample, head: HeadKind) -> f32 {
    match head {
        HeadKind::Steering => s.steering,
        HeadKind::Throttle => s.throttle,
    }
}

fn run_stage(
    varmap: &VarMap,
    net: &PilotNet,
    head: HeadKind,
    data: &Dataset,
    config: &TrainConfig,
    cancel: &AtomicBool,
    progress: &mut impl FnMut(TrainEvent),
) -> Result<StageReport, ModelError> {
    let vars = vars_of(varmap, head);
    let params = ParamsAdamW { lr: config.lr, weight_decay: 0.0, ..ParamsAdamW::default() };
    let mut adam = AdamW::new(vars.iter().map(|(_, v)| v.clone()).collect(), params)?;
    let stage_seed = config.seed ^ if head == HeadKind::Steering { 0x5157 } else { 0x7407 };
    let mut rng = SplitMix64::new(stage_seed);
    let batch = config.batch.max(1);
    let batches = data.train.len().div_ceil(batch);
    let mean = data.train.iter().map(|s| f64::from(label(s, head))).sum::<f64>()
        / data.train.len().max(1) as f64;
    let baseline_val_loss = (!data.val.is_empty()).then(|| {
        data.val.iter().map(|s| (f64::from(label(s, head)) - mean).powi(2)).sum::<f64>()
            / data.val.len() as f64
    });
    let mut report = StageReport {
        head,
        epochs: Vec::new(),
        best_epoch: 0,
        best_loss: f64::INFINITY,
        baseline_val_loss,
    };
    let mut best: Option<Vec<Tensor>> = None;
    'epochs: for epoch in 1..=config.epochs {
        let started = Instant::now();
        let mut order: Vec<usize> = (0..data.train.len()).collect();
        for i in (1..order.len()).rev() {
            order.swap(i, (rng.next_u64() % (i as u64 + 1)) as usize);
        }
        let (mut loss_sum, mut seen) = (0.0, 0usize);
        for (b, chunk) in order.chunks(batch).enumerate() {
            if cancel.load(Ordering::SeqCst) {
                break 'epochs;
            }
            let mut inputs = Vec::with_capacity(chunk.len());
            let mut targets = Vec::with_capacity(chunk.len());
            for &i in chunk {
                let s = &data.train[i];
                let (input, steering) = config.augment.apply(&s.input, s.steering, &mut rng);
                inputs.push(input);
                targets.push(match head {
                    HeadKind::Steering => steering,
                    HeadKind::Throttle => s.throttle,
                });
            }
            let x = batch_tensor(&inputs)?;
            let mask = dropout_mask(chunk.len(), &mut rng)?;
            let features = match head {
                HeadKind::Steering => net.features(&x, Some(&mask))?,
                // Frozen: no graph through the backbone, so no gradient reaches it.
                HeadKind::Throttle => net.features(&x, None)?.detach().mul(&mask)?,
            };
            let pred = net.head(head).forward(&features)?;
            let target = Tensor::from_vec(targets, chunk.len(), &crate::model::device())?;
            let loss = candle_nn::loss::mse(&pred, &target)?;
            adam.backward_step(&loss)?;
            let l = f64::from(loss.to_scalar::<f32>()?);
            loss_sum += l * chunk.len() as f64;
            seen += chunk.len();
            progress(TrainEvent::Batch { head, epoch, batch: b + 1, batches, loss: l });
        }
        let train_loss = loss_sum / seen.max(1) as f64;
        let samples_per_s = seen as f64 / started.elapsed().as_secs_f64().max(1e-9);
        let val_loss = validate(net, head, &data.val, batch)?;
        let score = val_loss.unwrap_or(train_loss);
        let is_best = score < report.best_loss;
        if is_best {
            report.best_loss = score;
            report.best_epoch = epoch;
            best = Some(
                vars.iter()
                    .map(|(_, v)| v.as_tensor().copy())
                    .collect::<candle_core::Result<_>>()?,
            );
        }
        let e = EpochReport { head, epoch, train_loss, val_loss, samples_per_s, best: is_best };
        progress(TrainEvent::Epoch(e.clone()));
        report.epochs.push(e);
    }
    if let Some(best) = best {
        for ((_, var), t) in vars.iter().zip(best) {
            var.set(&t)?;
        }
    }
    Ok(report)
}

fn validate(
    net: &PilotNet,
    head: HeadKind,
    val: &[Sample],
    batch: usize,
) -> Result<Option<f64>, ModelError> {
    if val.is_empty() {
        return Ok(None);
    }
    let mut sum = 0.0;
    for chunk in val.chunks(batch) {
        let x = batch_tensor(chunk.iter().map(|s| &s.input))?;
        let f = net.features(&x, None)?;
        let pred: Vec<f32> = net.head(head).forward(&f)?.to_vec1()?;
        sum += pred
            .iter()
            .zip(chunk)
            .map(|(p, s)| (f64::from(*p) - f64::from(label(s, head))).powi(2))
            .sum::<f64>();
    }
    Ok(Some(sum / val.len() as f64))
}

//! One training loop for both stages of the method. Stage 1 trains the backbone and the
//! steering head on steering labels. Stage 2 keeps the backbone frozen (its features are
//! detached, so it gets no gradient and no optimizer state) and trains only the throttle head on
//! throttle labels. Both heads live on the one backbone, so the result is already the merged
//! two-head model. MSE, Adam, learning rate 1e-4, batch 100 by default.
//!
//! Each stage keeps the weights of its best validation epoch. Cancelling (at any batch) ends
//! the run with the best weights so far. Runs with the same seed and data give the same losses.
//! With a checkpoint file, every epoch ends with a [`Checkpoint`] written, so that a cancelled
//! or killed run resumes at the epoch after the last one saved and finishes as the uninterrupted
//! run would have, bit for bit; the file is removed when the run completes.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use candle_core::{Tensor, Var};
use candle_nn::VarMap;

use super::augment::Augment;
use super::checkpoint::{Checkpoint, Fingerprint, Position};
use super::dataset::Dataset;
use super::report::{TrainEvent, TrainReport};
use super::stage::StageRun;
use crate::model::file::{HeadState, Model, ModelError, ModelMeta, SessionRef, TrainingInfo};
use crate::model::pilotnet::{HeadKind, PilotNet};

/// Which heads to train.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// Stage 1: backbone and steering head.
    Steering,
    /// Stage 2 only: the throttle head on a frozen backbone (needs a trained model to start).
    Throttle,
    /// Stage 1 then stage 2.
    Both,
}

impl std::fmt::Display for Stage {
    /// As the train screen names it: "steering", "steering+throttle", "throttle (frozen)".
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Steering => "steering",
            Self::Both => "steering+throttle",
            Self::Throttle => "throttle (frozen)",
        })
    }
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
    /// Where the run keeps its checkpoint (none when `None`).
    pub checkpoint: Option<PathBuf>,
    /// Go on from the checkpoint instead of starting over.
    pub resume: bool,
    /// The backbone's convolution (pitwall's fast op unless comparing with candle's).
    pub conv: crate::model::pilotnet::ConvImpl,
    /// Also write the weights of the run's final epoch here (the result keeps the best
    /// validation epoch's), so both can be judged on the track.
    pub last_epoch: Option<PathBuf>,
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
            checkpoint: None,
            resume: false,
            conv: crate::model::pilotnet::ConvImpl::default(),
            last_epoch: None,
        }
    }
}

/// Trains on `data` from `start` (or from seeded weights, or from the checkpoint when
/// resuming), reporting to `progress`, on a pool thread ([`crate::threads::on_pool`]): the
/// convolution's passes and candle's matrix multiplies wait for their helpers there without
/// sleeping.
pub fn train(
    start: Option<&Model>,
    data: &Dataset,
    config: &TrainConfig,
    cancel: &AtomicBool,
    progress: impl FnMut(TrainEvent) + Send,
) -> Result<(Model, TrainReport), ModelError> {
    crate::threads::on_pool(|| train_here(start, data, config, cancel, progress))
}

fn train_here(
    start: Option<&Model>,
    data: &Dataset,
    config: &TrainConfig,
    cancel: &AtomicBool,
    mut progress: impl FnMut(TrainEvent),
) -> Result<(Model, TrainReport), ModelError> {
    let (varmap, net) = PilotNet::seeded(config.seed)?;
    let net = net.with_conv(config.conv);
    let fingerprint = Fingerprint::of(data, config);
    let resumed = match (&config.checkpoint, config.resume) {
        (Some(path), true) => {
            let checkpoint = Checkpoint::load(path)?;
            checkpoint.check(path, &fingerprint)?;
            Some(checkpoint)
        }
        (None, true) => {
            return Err(ModelError::Invalid {
                path: PathBuf::new(),
                problem: "resuming needs a checkpoint file".into(),
            });
        }
        _ => None,
    };
    let mut position = start_position(&varmap, start, resumed.as_ref(), data)?;
    let heads: &[HeadKind] = match config.stage {
        Stage::Steering => &[HeadKind::Steering],
        Stage::Throttle => &[HeadKind::Throttle],
        Stage::Both => &[HeadKind::Steering, HeadKind::Throttle],
    };
    let mut run = StageRun {
        varmap: &varmap,
        net: &net,
        data,
        config,
        fingerprint,
        moments: resumed.as_ref().map(|c| (c.group("adam."), c.group("best."))),
    };
    let mut cancelled = false;
    let mut last_weights = None;
    while position.stage < heads.len() {
        let head = heads[position.stage];
        let final_stage = position.stage + 1 == heads.len();
        let snapshot = final_stage && config.last_epoch.is_some();
        let (stage, last) = run.stage(head, &mut position, cancel, snapshot, &mut progress)?;
        last_weights = last;
        let state = HeadState {
            // A stage cancelled before its first epoch ended trained nothing.
            trained: !stage.epochs.is_empty(),
            epochs: stage.epochs.len() as u32,
            train_loss: stage.epochs.last().map(|e| e.train_loss),
            val_loss: stage
                .epochs
                .iter()
                .find(|e| e.epoch == stage.best_epoch)
                .and_then(|e| e.val_loss),
        };
        match head {
            HeadKind::Steering => position.meta.heads.steering = state,
            HeadKind::Throttle => position.meta.heads.throttle = state,
        }
        position.done.push(stage);
        if cancel.load(Ordering::SeqCst) {
            cancelled = true;
            break;
        }
        position.stage += 1;
        position.next_epoch = 1;
        position.current = None;
        position.adam_step = 0;
        if position.stage < heads.len() {
            run.save(&position, None, None)?;
        }
    }
    if let (false, Some(path)) = (cancelled, &config.checkpoint) {
        // Done: the model file is the result; a stale checkpoint could only mislead a resume.
        let _ = std::fs::remove_file(path);
    }
    let mut meta = position.meta;
    meta.created_at = crate::recording::clock::now_rfc3339();
    meta.pitwall_version = env!("CARGO_PKG_VERSION").into();
    meta.training = Some(training_info(data, config));
    if let (false, Some(path), Some(last)) = (cancelled, &config.last_epoch, last_weights) {
        let last_epoch = position.done.last().and_then(|s| s.epochs.last());
        save_last_epoch(&varmap, &meta, &last, last_epoch, path)?;
    }
    let report = TrainReport {
        stages: position.done,
        train_samples: data.train.len(),
        val_samples: data.val.len(),
        sessions: data.sessions.clone(),
        cancelled,
    };
    Ok((Model::from_varmap(&varmap, meta)?, report))
}

/// Writes the model as it was after the final epoch: `last` holds the final stage's weights
/// then, the varmap the best epoch's (restored after this).
fn save_last_epoch(
    varmap: &VarMap,
    meta: &ModelMeta,
    last: &[(String, Tensor)],
    epoch: Option<&crate::train::EpochReport>,
    path: &std::path::Path,
) -> Result<(), ModelError> {
    let vars = varmap.data().lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let mut best = Vec::with_capacity(last.len());
    for (name, t) in last {
        if let Some(var) = vars.get(name) {
            best.push((var.clone(), var.as_tensor().copy()?));
            var.set(t)?;
        }
    }
    drop(vars);
    let mut meta = meta.clone();
    if let Some(e) = epoch {
        let head = match e.head {
            HeadKind::Steering => &mut meta.heads.steering,
            HeadKind::Throttle => &mut meta.heads.throttle,
        };
        head.train_loss = Some(e.train_loss);
        head.val_loss = e.val_loss;
    }
    let written = Model::from_varmap(varmap, meta).and_then(|m| m.save(path));
    for (var, t) in best {
        var.set(&t)?;
    }
    written
}

/// Where a run starts: at a checkpoint's position with its weights, or at the first epoch
/// from `start`'s weights (or the seeded ones, with the data's frame size and crop).
fn start_position(
    varmap: &VarMap,
    start: Option<&Model>,
    resumed: Option<&Checkpoint>,
    data: &Dataset,
) -> Result<Position, ModelError> {
    if let Some(checkpoint) = resumed {
        load_into(varmap, &checkpoint.group("w."))?;
        return Ok(checkpoint.position.clone());
    }
    let meta = match start {
        Some(model) => {
            load_into(varmap, model.tensors())?;
            model.meta.clone()
        }
        None => ModelMeta { preprocess: data.spec, ..ModelMeta::untrained() },
    };
    Ok(Position {
        stage: 0,
        next_epoch: 1,
        adam_step: 0,
        rng_state: 0,
        current: None,
        done: Vec::new(),
        meta,
    })
}

fn training_info(data: &Dataset, config: &TrainConfig) -> TrainingInfo {
    TrainingInfo {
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
        // The thread count explains the run's speed; it does not change the weights (the weight
        // gradient's partial sums are fixed by the batch, not by the threads).
        settings: [
            ("augment".to_owned(), format!("{:?}", config.augment)),
            ("threads".to_owned(), crate::threads::cores().to_string()),
        ]
        .into_iter()
        .chain(data.config.settings())
        .collect(),
    }
}

pub(super) fn vars_of(varmap: &VarMap, head: HeadKind) -> Vec<(String, Var)> {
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

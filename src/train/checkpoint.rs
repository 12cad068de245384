//! The training checkpoint: everything a run needs to go on exactly where it stopped, written
//! atomically after every epoch, so a cancelled or killed run resumes (`pitwall train --resume`)
//! and ends with the same weights and losses as a run that was never interrupted.
//!
//! One safetensors file: the weights (`w.NAME`), the current stage's best weights so far
//! (`best.NAME`), Adam's moments (`adam.m.NAME`, `adam.v.NAME`), and in the header, under the key
//! `pitwall-checkpoint`, JSON with the position (stage, next epoch, Adam's step, the random
//! stream), the reports so far and the run's fingerprint: the data (sessions, edit revisions,
//! sample counts) and the settings that must match for a resume to mean anything. The number of
//! epochs may differ: a resume with more epochs trains on.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use candle_core::{DType, Tensor};
use safetensors::{Dtype, SafeTensors};

use super::dataset::{Dataset, SessionUse};
use super::report::StageReport;
use super::trainer::{Stage, TrainConfig};
use crate::model::file::{ModelError, ModelMeta};

/// The header key of the checkpoint's JSON.
pub const CHECKPOINT_KEY: &str = "pitwall-checkpoint";
const FORMAT: u32 = 1;

/// What must be the same for a checkpoint to resume this run.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Fingerprint {
    /// Stages.
    pub stage: Stage,
    /// Batch size.
    pub batch: usize,
    /// Learning rate.
    pub lr: f64,
    /// Seed.
    pub seed: u64,
    /// Augmentation, as `Debug` prints it.
    pub augment: String,
    /// Sessions, revisions and frames.
    pub sessions: Vec<SessionUse>,
    /// Training samples.
    pub train_samples: usize,
    /// Validation samples.
    pub val_samples: usize,
}

impl Fingerprint {
    /// This run's.
    pub fn of(data: &Dataset, config: &TrainConfig) -> Self {
        Self {
            stage: config.stage,
            batch: config.batch,
            lr: config.lr,
            seed: config.seed,
            augment: format!("{:?}", config.augment),
            sessions: data.sessions.clone(),
            train_samples: data.train.len(),
            val_samples: data.val.len(),
        }
    }

    /// The first field that differs, as "field: checkpoint vs now".
    fn difference(&self, now: &Self) -> Option<String> {
        let (a, b) = (serde_json::to_value(self).ok()?, serde_json::to_value(now).ok()?);
        let (a, b) = (a.as_object()?, b.as_object()?);
        a.iter()
            .find(|(k, v)| b.get(*k) != Some(v))
            .map(|(k, v)| format!("{k}: {v} in the checkpoint, {} now", b.get(k).unwrap_or(v)))
    }
}

/// Where the run is.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Position {
    /// The stage in progress, an index into the run's stages.
    pub stage: usize,
    /// The first epoch still to train in it.
    pub next_epoch: u32,
    /// Adam's steps in this stage.
    pub adam_step: u64,
    /// The state of the stage's random stream.
    pub rng_state: u64,
    /// The stage so far (`None` at a stage's start).
    pub current: Option<StageReport>,
    /// Stages finished.
    pub done: Vec<StageReport>,
    /// The model's metadata so far (heads trained in finished stages).
    pub meta: ModelMeta,
}

#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Header {
    format: u32,
    fingerprint: Fingerprint,
    position: Position,
}

/// A checkpoint in memory.
#[derive(Debug, Clone)]
pub struct Checkpoint {
    /// The run it belongs to.
    pub fingerprint: Fingerprint,
    /// Where it stopped.
    pub position: Position,
    /// `w.*`, `best.*` and `adam.*` tensors.
    pub tensors: HashMap<String, Tensor>,
}

/// The default checkpoint beside the model file: `model.safetensors` ->
/// `model.checkpoint.safetensors`.
pub fn default_path(out: &Path) -> PathBuf {
    out.with_extension("checkpoint.safetensors")
}

fn invalid(path: &Path, problem: impl Into<String>) -> ModelError {
    ModelError::Invalid { path: path.to_owned(), problem: problem.into() }
}

impl Checkpoint {
    /// The tensors under `prefix`, with the prefix taken off their names.
    pub fn group(&self, prefix: &str) -> HashMap<String, Tensor> {
        self.tensors
            .iter()
            .filter_map(|(k, t)| k.strip_prefix(prefix).map(|k| (k.to_owned(), t.clone())))
            .collect()
    }

    /// Refuses a checkpoint of another run, naming the first difference.
    pub fn check(&self, path: &Path, now: &Fingerprint) -> Result<(), ModelError> {
        if self.fingerprint == *now {
            return Ok(());
        }
        let what = self.fingerprint.difference(now).unwrap_or_else(|| "its settings".into());
        Err(invalid(
            path,
            format!(
                "was written for a different run ({what}); train without --resume to start over"
            ),
        ))
    }

    /// Writes the checkpoint atomically.
    pub fn save(&self, path: &Path) -> Result<(), ModelError> {
        let mut tensors: Vec<(String, &Tensor)> =
            self.tensors.iter().map(|(k, t)| (k.clone(), t)).collect();
        tensors.sort_by(|a, b| a.0.cmp(&b.0));
        let header = Header {
            format: FORMAT,
            fingerprint: self.fingerprint.clone(),
            position: self.position.clone(),
        };
        let json = serde_json::to_string(&header)
            .map_err(|e| invalid(path, format!("cannot write the header: {e}")))?;
        crate::model::file::write_safetensors(path, &tensors, CHECKPOINT_KEY, json)
    }

    /// Reads a checkpoint; every problem names the file.
    pub fn load(path: &Path) -> Result<Self, ModelError> {
        let bytes = std::fs::read(path)
            .map_err(|source| ModelError::Io { path: path.to_owned(), source })?;
        let file = SafeTensors::deserialize(&bytes)
            .map_err(|e| invalid(path, format!("not a safetensors file ({e})")))?;
        let (_, meta) = SafeTensors::read_metadata(&bytes)
            .map_err(|e| invalid(path, format!("not a safetensors file ({e})")))?;
        let json = meta
            .metadata()
            .as_ref()
            .and_then(|m| m.get(CHECKPOINT_KEY))
            .ok_or_else(|| invalid(path, "not a pitwall training checkpoint"))?;
        let header: Header = serde_json::from_str(json)
            .map_err(|e| invalid(path, format!("bad checkpoint header: {e}")))?;
        if header.format != FORMAT {
            return Err(invalid(
                path,
                format!("checkpoint format {} (this pitwall reads {FORMAT})", header.format),
            ));
        }
        let mut tensors = HashMap::new();
        for (name, view) in file.tensors() {
            if view.dtype() != Dtype::F32 {
                return Err(invalid(path, format!("tensor `{name}` is not F32")));
            }
            let t = Tensor::from_raw_buffer(
                view.data(),
                DType::F32,
                view.shape(),
                &crate::model::device(),
            )?;
            tensors.insert(name, t);
        }
        Ok(Self { fingerprint: header.fingerprint, position: header.position, tensors })
    }
}

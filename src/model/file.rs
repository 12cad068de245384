//! Model files: one `.safetensors` file holding the weights under the names of
//! [`super::pilotnet`] and, in its header's `__metadata__` under the key `pitwall`, a JSON
//! [`ModelMeta`] that says what the model takes and how it was made. Keeping both in one file
//! means they cannot be separated or mismatched; `pitwall model info FILE` prints the metadata.
//!
//! Loading checks everything before building the network and says exactly what is wrong: not
//! a safetensors file, a foreign one (no pitwall metadata), a newer format, a bad field, a
//! missing, extra, mistyped or misshapen tensor.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use candle_core::{DType, Tensor};
use candle_nn::{VarBuilder, VarMap};
use safetensors::{Dtype, SafeTensors};
use serde::{Deserialize, Serialize};

use super::pilotnet::{HeadKind, INPUT_HEIGHT, INPUT_WIDTH, PilotNet, variables};
use super::preprocess::PreprocessSpec;

/// The `format` of pitwall model files.
pub const FORMAT: &str = "pitwall-pilotnet";
/// The newest format version this build reads and writes.
pub const FORMAT_VERSION: u32 = 1;
/// The normalisation the network applies to 0..255 pixels.
pub const NORMALISATION: &str = "x / 127.5 - 1";
/// The metadata key in the safetensors header.
pub const METADATA_KEY: &str = "pitwall";

/// What went wrong with a model file; every variant names it.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// Reading or writing failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not a usable pitwall model; `problem` says why.
    #[error("{}: {problem}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// A tensor operation failed (a bug, not bad input).
    #[error("model: {0}")]
    Tensor(#[from] candle_core::Error),
}

/// The network's input.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputSpec {
    /// Width in pixels (160).
    pub width: usize,
    /// Height in pixels (80).
    pub height: usize,
    /// Normalisation applied inside the network.
    pub normalisation: String,
}

/// Training state of one head.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeadState {
    /// Whether the head was trained; an untrained throttle head makes a steering-only model.
    pub trained: bool,
    /// Epochs trained.
    #[serde(default)]
    pub epochs: u32,
    /// Last training loss (MSE).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub train_loss: Option<f64>,
    /// Best validation loss (MSE).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub val_loss: Option<f64>,
}

/// Both heads.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Heads {
    /// Steering.
    pub steering: HeadState,
    /// Throttle.
    pub throttle: HeadState,
}

impl Heads {
    /// Which of them are trained.
    pub fn trained(&self) -> TrainedHeads {
        TrainedHeads { steering: self.steering.trained, throttle: self.throttle.trained }
    }
}

/// Which of a model's heads are trained, which says what it can drive: a model whose throttle
/// head is untrained steers while the cruise control holds the set speed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TrainedHeads {
    /// The steering head (and the backbone).
    pub steering: bool,
    /// The throttle head.
    pub throttle: bool,
}

impl TrainedHeads {
    /// A steering model: stage 1 done.
    pub const STEERING: Self = Self { steering: true, throttle: false };
    /// Both stages done.
    pub const BOTH: Self = Self { steering: true, throttle: true };

    /// Whether its throttle is left to the cruise control.
    pub fn steers_only(self) -> bool {
        !self.throttle
    }
}

impl std::fmt::Display for TrainedHeads {
    /// "steering", "steering+throttle", "throttle" or "untrained".
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match (self.steering, self.throttle) {
            (true, true) => "steering+throttle",
            (true, false) => "steering",
            (false, true) => "throttle",
            (false, false) => "untrained",
        })
    }
}

/// A session a model was trained on, at the edit revision it was read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SessionRef {
    /// Folder as given.
    pub path: String,
    /// Edit journal revision.
    pub revision: u64,
    /// Frames used.
    pub frames: usize,
}

/// How a model was trained.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainingInfo {
    /// The data.
    pub sessions: Vec<SessionRef>,
    /// Seed of initialisation, shuffling, dropout and augmentation.
    pub seed: u64,
    /// Batch size.
    pub batch_size: usize,
    /// Adam learning rate.
    pub learning_rate: f64,
    /// Every other setting, by name (augmentation, camera correction, smoothing...).
    #[serde(default)]
    pub settings: BTreeMap<String, String>,
}

/// Everything a model file says about itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelMeta {
    /// Always [`FORMAT`].
    pub format: String,
    /// [`FORMAT_VERSION`] when written by this build.
    pub format_version: u32,
    /// The pitwall version that wrote the file.
    pub pitwall_version: String,
    /// When, RFC 3339 UTC.
    pub created_at: String,
    /// The network input.
    pub input: InputSpec,
    /// Frame size and crop.
    pub preprocess: PreprocessSpec,
    /// Which heads are trained.
    pub heads: Heads,
    /// Training data and settings, when trained by pitwall.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub training: Option<TrainingInfo>,
}

impl ModelMeta {
    /// Metadata of an untrained network with the reference preprocessing.
    pub fn untrained() -> Self {
        Self {
            format: FORMAT.into(),
            format_version: FORMAT_VERSION,
            pitwall_version: env!("CARGO_PKG_VERSION").into(),
            created_at: crate::recording::clock::now_rfc3339(),
            input: InputSpec {
                width: INPUT_WIDTH,
                height: INPUT_HEIGHT,
                normalisation: NORMALISATION.into(),
            },
            preprocess: PreprocessSpec::default(),
            heads: Heads::default(),
            training: None,
        }
    }

    /// Whether a head is trained.
    pub fn trained(&self, head: HeadKind) -> bool {
        match head {
            HeadKind::Steering => self.heads.steering.trained,
            HeadKind::Throttle => self.heads.throttle.trained,
        }
    }

    fn validate(&self) -> Result<(), String> {
        if self.format != FORMAT {
            return Err(format!("`format` is {:?}, not {FORMAT:?}", self.format));
        }
        if self.format_version > FORMAT_VERSION || self.format_version == 0 {
            return Err(format!(
                "`format_version` {} is not one this pitwall reads (1..={FORMAT_VERSION}): \
                 the file was written by pitwall {}",
                self.format_version, self.pitwall_version
            ));
        }
        if (self.input.width, self.input.height) != (INPUT_WIDTH, INPUT_HEIGHT) {
            return Err(format!(
                "`input` is {}x{}; PilotNet here takes {INPUT_WIDTH}x{INPUT_HEIGHT}",
                self.input.width, self.input.height
            ));
        }
        if self.input.normalisation != NORMALISATION {
            return Err(format!(
                "`input.normalisation` is {:?}; this pitwall applies {NORMALISATION:?}",
                self.input.normalisation
            ));
        }
        self.preprocess.validate().map_err(|e| format!("`preprocess`: {e}"))
    }
}

/// A loaded model: the network, its metadata and its weights.
#[derive(Debug, Clone)]
pub struct Model {
    /// The network, ready for inference.
    pub net: PilotNet,
    /// What the file says.
    pub meta: ModelMeta,
    tensors: HashMap<String, Tensor>,
}

impl Model {
    /// Wraps trained variables (a training run's [`VarMap`]) with their metadata, as weights
    /// that take no gradient: the same network a file loads to.
    pub fn from_varmap(varmap: &VarMap, meta: ModelMeta) -> Result<Self, ModelError> {
        let data =
            varmap.data().lock().map_err(|_| candle_core::Error::Msg("varmap lock".into()))?;
        // A copy, so that training on afterwards leaves this model as it is now.
        let tensors: HashMap<String, Tensor> = data
            .iter()
            .map(|(k, v)| Ok((k.clone(), v.as_tensor().copy()?)))
            .collect::<candle_core::Result<_>>()?;
        drop(data);
        Self::from_tensors(tensors, meta)
    }

    /// Every model is made here. Its weights take no gradient, whatever they came from: a copy
    /// of a variable remembers it as its source for autograd, and the network would then run
    /// the training path (its weights repacked every frame) and keep the varmap alive.
    fn from_tensors(tensors: HashMap<String, Tensor>, meta: ModelMeta) -> Result<Self, ModelError> {
        let tensors: HashMap<String, Tensor> =
            tensors.into_iter().map(|(name, t)| (name, t.detach())).collect();
        let vb = VarBuilder::from_tensors(tensors.clone(), DType::F32, &crate::model::device());
        Ok(Self { net: PilotNet::new(&vb)?, meta, tensors })
    }

    /// The weights by variable name.
    pub fn tensors(&self) -> &HashMap<String, Tensor> {
        &self.tensors
    }

    /// Writes the model to `path` atomically.
    pub fn save(&self, path: &Path) -> Result<(), ModelError> {
        let mut tensors = Vec::new();
        for (name, _) in variables() {
            let t = self.tensors.get(&name).ok_or_else(|| ModelError::Invalid {
                path: path.to_owned(),
                problem: format!("the model has no tensor `{name}`"),
            })?;
            tensors.push((name, t));
        }
        let meta = serde_json::to_string(&self.meta)
            .map_err(|e| invalid(path, format!("cannot write the metadata: {e}")))?;
        write_safetensors(path, &tensors, METADATA_KEY, meta)
    }

    /// Reads and checks a model file.
    pub fn load(path: &Path) -> Result<Self, ModelError> {
        let bytes = std::fs::read(path)
            .map_err(|source| ModelError::Io { path: path.to_owned(), source })?;
        let meta = read_meta(path, &bytes)?;
        let file = SafeTensors::deserialize(&bytes)
            .map_err(|e| invalid(path, format!("not a safetensors file ({e})")))?;
        let expected: HashMap<String, Vec<usize>> = variables().into_iter().collect();
        let mut extra: Vec<String> = file
            .names()
            .into_iter()
            .filter(|n| !expected.contains_key(*n))
            .map(str::to_owned)
            .collect();
        if !extra.is_empty() {
            extra.sort();
            return Err(invalid(path, format!("unexpected tensors: {}", extra.join(", "))));
        }
        let mut tensors = HashMap::new();
        for (name, shape) in variables() {
            let view = file
                .tensor(&name)
                .map_err(|_| invalid(path, format!("tensor `{name}` is missing")))?;
            if view.dtype() != Dtype::F32 {
                return Err(invalid(
                    path,
                    format!("tensor `{name}` is {:?}, not F32", view.dtype()),
                ));
            }
            if view.shape() != shape.as_slice() {
                return Err(invalid(
                    path,
                    format!(
                        "tensor `{name}` has shape {:?}; PilotNet needs {shape:?}",
                        view.shape()
                    ),
                ));
            }
            let t =
                Tensor::from_raw_buffer(view.data(), DType::F32, &shape, &crate::model::device())?;
            let finite = t.flatten_all()?.to_vec1::<f32>()?.iter().all(|v| v.is_finite());
            if !finite {
                return Err(invalid(path, format!("tensor `{name}` holds NaN or infinite values")));
            }
            tensors.insert(name, t);
        }
        Self::from_tensors(tensors, meta)
    }
}

/// Writes f32 `tensors` in this order, with `json` under `key` in the header, to `path`
/// atomically (model files and training checkpoints).
pub fn write_safetensors(
    path: &Path,
    tensors: &[(String, &Tensor)],
    key: &str,
    json: String,
) -> Result<(), ModelError> {
    let mut buffers: Vec<(&str, Vec<usize>, Vec<u8>)> = Vec::new();
    for (name, t) in tensors {
        let values: Vec<f32> = t.flatten_all()?.to_vec1()?;
        let bytes = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        buffers.push((name, t.dims().to_vec(), bytes));
    }
    let views = buffers
        .iter()
        .map(|(name, shape, bytes)| {
            safetensors::tensor::TensorView::new(Dtype::F32, shape.clone(), bytes)
                .map(|v| ((*name).to_owned(), v))
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| invalid(path, format!("cannot lay out the tensors: {e}")))?;
    let bytes = safetensors::serialize(views, Some(HashMap::from([(key.to_owned(), json)])))
        .map_err(|e| invalid(path, format!("cannot serialise: {e}")))?;
    crate::files::write_atomic(path, &bytes)
        .map_err(|source| ModelError::Io { path: path.to_owned(), source })
}

/// Reads just the metadata of a model file (for `model info`).
pub fn read_meta(path: &Path, bytes: &[u8]) -> Result<ModelMeta, ModelError> {
    let (_, header) = SafeTensors::read_metadata(bytes)
        .map_err(|e| invalid(path, format!("not a safetensors file ({e})")))?;
    let Some(json) = header.metadata().as_ref().and_then(|m| m.get(METADATA_KEY)) else {
        let mut names: Vec<String> = header.tensors().into_keys().collect();
        names.sort();
        names.truncate(4);
        return Err(invalid(
            path,
            format!(
                "a safetensors file without pitwall metadata (not a pitwall model; its tensors \
                 start {})",
                names.join(", ")
            ),
        ));
    };
    let meta: ModelMeta = serde_json::from_str(json)
        .map_err(|e| invalid(path, format!("bad pitwall metadata: {e}")))?;
    meta.validate().map_err(|e| invalid(path, e))?;
    Ok(meta)
}

fn invalid(path: &Path, problem: String) -> ModelError {
    ModelError::Invalid { path: path.to_owned(), problem }
}

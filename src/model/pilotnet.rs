//! PilotNet at 160 x 80 with one convolutional backbone and two heads, as the method gives it
//! (Wadekar et al. 2021; the README's "The model").
//!
//! ```text
//! input   3 x 80 x 160, pixel values 0..255 (normalised here: x / 127.5 - 1, which the fast
//!         convolution folds into conv1's weights and bias)
//! conv1   24 @ 5x5 /2  -> 24 x 38 x 78   ELU      backbone.conv1.{weight,bias}
//! conv2   36 @ 5x5 /2  -> 36 x 17 x 37   ELU      backbone.conv2.*
//! conv3   48 @ 5x5 /2  -> 48 x  7 x 17   ELU      backbone.conv3.*
//! conv4   64 @ 3x3     -> 64 x  5 x 15   ELU      backbone.conv4.*
//! conv5   64 @ 3x3     -> 64 x  3 x 13   ELU      backbone.conv5.*
//! dropout 0.5 (training only), flatten -> 2496
//! head    fc1 100 ELU, fc2 50 ELU, fc3 10 ELU, fc4 1    steering.fc{1..4}.{weight,bias}
//! head    the same shape                                  throttle.fc{1..4}.{weight,bias}
//! ```
//!
//! The variable names above are the stable names in model files. Weights are initialised as
//! PyTorch initialises `Conv2d` and `Linear` (uniform in +-1/sqrt(`fan_in`)), from a seed, so that
//! seeded training runs repeat exactly.

use candle_core::{DType, Module, Tensor};
use candle_nn::{Conv2d, Conv2dConfig, VarBuilder, VarMap};

use std::sync::{Arc, OnceLock};

use super::conv::{FrozenConv, InputLayout, conv2d_stack};
use super::head::DENSE;
pub use super::head::Head;
use crate::sim::rng::SplitMix64;

/// Input height.
pub const INPUT_HEIGHT: usize = 80;
/// Input width.
pub const INPUT_WIDTH: usize = 160;
/// The input normalisation, `x · INPUT_SCALE + INPUT_SHIFT` (`x / 127.5 - 1`).
const INPUT_SCALE: f64 = 1.0 / 127.5;
/// See [`INPUT_SCALE`].
const INPUT_SHIFT: f64 = -1.0;
/// Features after the backbone: 64 x 3 x 13.
pub const FEATURES: usize = 2496;
/// Dropout probability after the backbone (training only).
pub const DROPOUT: f64 = 0.5;

/// The two heads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HeadKind {
    /// Steering, -1..1.
    Steering,
    /// Throttle, 0..1.
    Throttle,
}

impl HeadKind {
    /// The variable prefix.
    pub fn name(self) -> &'static str {
        match self {
            Self::Steering => "steering",
            Self::Throttle => "throttle",
        }
    }
}

/// Every variable of the network with its shape, in a fixed order.
pub fn variables() -> Vec<(String, Vec<usize>)> {
    let mut out = Vec::new();
    for (i, (cin, cout, k)) in CONVS.iter().enumerate() {
        out.push((format!("backbone.conv{}.weight", i + 1), vec![*cout, *cin, *k, *k]));
        out.push((format!("backbone.conv{}.bias", i + 1), vec![*cout]));
    }
    for head in [HeadKind::Steering, HeadKind::Throttle] {
        for (i, (fin, fout)) in DENSE.iter().enumerate() {
            out.push((format!("{}.fc{}.weight", head.name(), i + 1), vec![*fout, *fin]));
            out.push((format!("{}.fc{}.bias", head.name(), i + 1), vec![*fout]));
        }
    }
    out
}

/// (in channels, out channels, kernel) of conv1..conv5; the first three have stride 2.
const CONVS: [(usize, usize, usize); 5] =
    [(3, 24, 5), (24, 36, 5), (36, 48, 5), (48, 64, 3), (64, 64, 3)];

/// Which convolution the backbone runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ConvImpl {
    /// pitwall's op ([`super::conv`]), forward and both gradients.
    #[default]
    Fast,
    /// candle's own `conv2d` (for comparisons and tests).
    Stock,
}

/// The network.
#[derive(Debug, Clone)]
pub struct PilotNet {
    convs: Vec<Conv2d>,
    steering: Head,
    throttle: Head,
    conv_impl: ConvImpl,
    /// The backbone packed for inference, made on the first forward pass of weights that take
    /// no gradient (they never change then); clones share it.
    frozen: Arc<OnceLock<Result<Vec<FrozenConv>, String>>>,
}

impl PilotNet {
    /// Builds the network from variables named as in the module docs.
    pub fn new(vb: &VarBuilder) -> candle_core::Result<Self> {
        let backbone = vb.pp("backbone");
        let convs = CONVS
            .iter()
            .enumerate()
            .map(|(i, (cin, cout, k))| {
                let cfg = Conv2dConfig { stride: if i < 3 { 2 } else { 1 }, ..Default::default() };
                candle_nn::conv2d(*cin, *cout, *k, cfg, backbone.pp(format!("conv{}", i + 1)))
            })
            .collect::<candle_core::Result<_>>()?;
        Ok(Self {
            convs,
            steering: Head::new(&vb.pp(HeadKind::Steering.name()))?,
            throttle: Head::new(&vb.pp(HeadKind::Throttle.name()))?,
            conv_impl: ConvImpl::default(),
            frozen: Arc::default(),
        })
    }

    /// The same network running `conv_impl`.
    #[must_use]
    pub fn with_conv(mut self, conv_impl: ConvImpl) -> Self {
        self.conv_impl = conv_impl;
        self
    }

    /// A new network in a fresh [`VarMap`], initialised from `seed`.
    pub fn seeded(seed: u64) -> candle_core::Result<(VarMap, Self)> {
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DType::F32, &crate::model::device());
        let net = Self::new(&vb)?;
        reinitialise(&varmap, seed)?;
        Ok((varmap, net))
    }

    /// (n, 3, 80, 160) pixels to (n, 2496) features. `dropout_mask`, when training, is an
    /// (n, 2496) tensor of 0 and 1/(1-p) (see [`dropout_mask`]).
    pub fn features(
        &self,
        x: &Tensor,
        dropout_mask: Option<&Tensor>,
    ) -> candle_core::Result<Tensor> {
        let x = match self.conv_impl {
            ConvImpl::Stock => {
                // One pass, not `x / 127.5 - 1` (two); the same numbers (candle computes each
                // step unfused).
                let mut x = x.affine(INPUT_SCALE, INPUT_SHIFT)?;
                for conv in &self.convs {
                    x = conv.forward(&x)?.elu(1.0)?;
                }
                x
            }
            ConvImpl::Fast => self.fast_backbone(x)?,
        };
        let x = x.flatten_from(1)?;
        match dropout_mask {
            Some(mask) => x.mul(mask),
            None => Ok(x),
        }
    }

    /// The backbone on pitwall's convolution: raw pixels to (n, 64, 3, 13).
    fn fast_backbone(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let trains = self
            .convs
            .iter()
            .any(|c| c.weight().track_op() || c.bias().is_some_and(candle_core::Tensor::track_op));
        // The camera image comes in NCHW and needs no gradient; the op writes NHWC. When the
        // weights take gradients (training), the five layers are one op, which keeps autograd's
        // bookkeeping out from between them; otherwise (a loaded model) layer by layer with
        // the weights packed once, each activation freed as the next is made.
        let x = if trains {
            let layers = self.folded_layers()?;
            let refs: Vec<_> = layers.iter().map(|(w, b, s)| (w, b, *s)).collect();
            conv2d_stack(x, &refs, InputLayout::Nchw, false, true)?
        } else {
            let frozen = self.frozen.get_or_init(|| {
                let layers = self.folded_layers().map_err(|e| e.to_string())?;
                layers
                    .iter()
                    .enumerate()
                    .map(|(i, (w, b, stride))| {
                        let layout = if i == 0 { InputLayout::Nchw } else { InputLayout::Nhwc };
                        FrozenConv::new(w, b, *stride, layout, true).map_err(|e| e.to_string())
                    })
                    .collect()
            });
            let frozen = frozen.as_ref().map_err(|e| candle_core::Error::Msg(e.clone()))?;
            let mut x = x.clone();
            for layer in frozen {
                x = layer.forward(&x)?;
            }
            x
        };
        // Back to (N, C, H, W), the order the dense head's weights were trained in.
        x.permute((0, 3, 1, 2))?.contiguous()
    }

    /// Each layer's weight, bias and stride, the input's normalisation folded into the first
    /// layer, which then reads the pixels as they are: `w·(a·x + c) + b = (a·w)·x + (b + c·Σw)`.
    /// That saves a single-threaded pass over the batch (2.4 ms at batch 100) and its 15 MB;
    /// autograd takes the gradient through the two small tensors.
    fn folded_layers(&self) -> candle_core::Result<Vec<(Tensor, Tensor, usize)>> {
        let mut layers = Vec::with_capacity(self.convs.len());
        for (i, conv) in self.convs.iter().enumerate() {
            let Some(bias) = conv.bias() else {
                candle_core::bail!("pilotnet: a convolution without its bias");
            };
            let stride = conv.config().stride;
            if i == 0 {
                let weight = conv.weight().affine(INPUT_SCALE, 0.0)?;
                let shift = conv.weight().sum((1, 2, 3))?.affine(INPUT_SHIFT, 0.0)?;
                layers.push((weight, (bias + shift)?, stride));
            } else {
                layers.push((conv.weight().clone(), bias.clone(), stride));
            }
        }
        Ok(layers)
    }

    /// A head.
    pub fn head(&self, kind: HeadKind) -> &Head {
        match kind {
            HeadKind::Steering => &self.steering,
            HeadKind::Throttle => &self.throttle,
        }
    }

    /// Inference: (n, 3, 80, 160) pixels to (n,) steering and, when asked, (n,) throttle.
    pub fn forward(
        &self,
        x: &Tensor,
        with_throttle: bool,
    ) -> candle_core::Result<(Tensor, Option<Tensor>)> {
        let f = self.features(x, None)?;
        let steering = self.steering.forward(&f)?;
        let throttle = if with_throttle { Some(self.throttle.forward(&f)?) } else { None };
        Ok((steering, throttle))
    }
}

/// An inverted-dropout mask for `n` samples: each feature kept with probability 1-p and scaled
/// by 1/(1-p), drawn from `rng` (candle's CPU random source cannot be seeded).
pub fn dropout_mask(n: usize, rng: &mut SplitMix64) -> candle_core::Result<Tensor> {
    let keep = 1.0 - DROPOUT;
    let scale = (1.0 / keep) as f32;
    let mask: Vec<f32> =
        (0..n * FEATURES).map(|_| if rng.next_f64() < keep { scale } else { 0.0 }).collect();
    Tensor::from_vec(mask, (n, FEATURES), &crate::model::device())
}

/// Sets every variable of `varmap` to PyTorch's default initialisation, drawn from `seed`
/// and the variable's name (so the order variables were created in does not matter).
pub fn reinitialise(varmap: &VarMap, seed: u64) -> candle_core::Result<()> {
    let shapes: std::collections::HashMap<String, Vec<usize>> = variables().into_iter().collect();
    let data = varmap.data().lock().map_err(|_| candle_core::Error::Msg("varmap lock".into()))?;
    for (name, var) in data.iter() {
        // A bias takes the fan-in of its layer's weight.
        let weight = name.replace(".bias", ".weight");
        let fan_in: usize = shapes.get(&weight).map_or(1, |s| s[1..].iter().product());
        let bound = 1.0 / (fan_in as f64).sqrt();
        let mut rng = SplitMix64::new(seed ^ fnv1a(name));
        let values: Vec<f32> =
            (0..var.elem_count()).map(|_| ((rng.next_f64() * 2.0 - 1.0) * bound) as f32).collect();
        var.set(&Tensor::from_vec(values, var.shape(), &crate::model::device())?)?;
    }
    Ok(())
}

fn fnv1a(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

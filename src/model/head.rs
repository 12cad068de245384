//! One of PilotNet's fully connected heads (fc1 100 ELU, fc2 50 ELU, fc3 10 ELU, fc4 1), and
//! the same layers packed for a loaded model.
//!
//! A dense layer is a 1x1 convolution of a 1x1 image whose channels are the layer's inputs, so
//! a loaded model's head runs on the convolution's kernels ([`FrozenConv`]) with its weights
//! packed once, as the backbone does. In candle's small ops, one frame's head was about a
//! twentieth of the frame: four matrix products, each with its bias and ELU a separate op
//! and buffer. Training keeps candle's layers, which autograd differentiates; the packed layers
//! compute the same sums in another order, so the two agree to rounding (the tests say how
//! closely), not bit for bit.

use std::sync::{Arc, OnceLock};

use candle_core::{Module, Tensor};
use candle_nn::{Linear, VarBuilder};

use super::conv::{FrozenConv, InputLayout};

/// (in, out) of fc1..fc4.
pub(super) const DENSE: [(usize, usize); 4] =
    [(super::pilotnet::FEATURES, 100), (100, 50), (50, 10), (10, 1)];

/// One fully connected head.
#[derive(Debug, Clone)]
pub struct Head {
    layers: Vec<Linear>,
    /// The layers packed for inference, made on the first forward pass of weights that take
    /// no gradient; clones share it.
    frozen: Arc<OnceLock<Result<Vec<FrozenConv>, String>>>,
}

impl Head {
    pub(super) fn new(vb: &VarBuilder) -> candle_core::Result<Self> {
        let layers = DENSE
            .iter()
            .enumerate()
            .map(|(i, (fin, fout))| candle_nn::linear(*fin, *fout, vb.pp(format!("fc{}", i + 1))))
            .collect::<candle_core::Result<_>>()?;
        Ok(Self { layers, frozen: Arc::default() })
    }

    /// Whether any weight or bias takes part in autograd (training).
    fn trains(&self) -> bool {
        self.layers.iter().any(|l| l.weight().track_op() || l.bias().is_some_and(Tensor::track_op))
    }

    /// (n, 2496) features to (n,) outputs.
    pub fn forward(&self, features: &Tensor) -> candle_core::Result<Tensor> {
        if self.trains() {
            return self.forward_candle(features);
        }
        let frozen = self.frozen.get_or_init(|| self.packed().map_err(|e| e.to_string()));
        let frozen = frozen.as_ref().map_err(|e| candle_core::Error::Msg(e.clone()))?;
        let (n, fin) = features.dims2()?;
        let mut x = features.reshape((n, 1, 1, fin))?;
        for layer in frozen {
            x = layer.forward(&x)?;
        }
        x.flatten_all()
    }

    /// Candle's layers, as training runs them.
    fn forward_candle(&self, features: &Tensor) -> candle_core::Result<Tensor> {
        let mut x = features.clone();
        for (i, layer) in self.layers.iter().enumerate() {
            x = layer.forward(&x)?;
            if i + 1 < self.layers.len() {
                x = x.elu(1.0)?;
            }
        }
        x.squeeze(1)
    }

    /// Each layer as a 1x1 convolution, ELU after all but the last.
    fn packed(&self) -> candle_core::Result<Vec<FrozenConv>> {
        let last = self.layers.len().saturating_sub(1);
        self.layers
            .iter()
            .enumerate()
            .map(|(i, layer)| {
                let (fout, fin) = layer.weight().dims2()?;
                let Some(bias) = layer.bias() else {
                    candle_core::bail!("pilotnet: a dense layer without its bias");
                };
                let weight = layer.weight().reshape((fout, fin, 1, 1))?;
                FrozenConv::new(&weight, bias, 1, InputLayout::Nhwc, i < last)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::HeadKind;
    use crate::model::file::{Model, ModelMeta};
    use crate::model::pilotnet::FEATURES;

    /// The packed layers against candle's on a loaded model's weights: the same outputs to
    /// rounding, for one frame and for a batch (whose rows go through whole tiles).
    #[test]
    fn the_packed_head_matches_candles_layers() {
        let (varmap, _) = crate::model::PilotNet::seeded(4).unwrap();
        let model = Model::from_varmap(&varmap, ModelMeta::untrained()).unwrap();
        let head = model.net.head(HeadKind::Steering);
        assert!(!head.trains(), "a loaded model's head takes no gradient");
        for n in [1, 7] {
            let f = Tensor::rand(-2f32, 2f32, (n, FEATURES), &crate::model::device()).unwrap();
            let packed = head.forward(&f).unwrap().to_vec1::<f32>().unwrap();
            let candle = head.forward_candle(&f).unwrap().to_vec1::<f32>().unwrap();
            assert_eq!(packed.len(), n);
            for (p, c) in packed.iter().zip(&candle) {
                assert!((p - c).abs() <= 1e-5 * c.abs().max(1.0), "{n} rows: {p} against {c}");
            }
        }
    }
}

//! A stack of convolutions, each with its bias and ELU, as one candle op: the whole backbone of
//! PilotNet in one node of the graph.
//!
//! Layer by layer ([`super::Conv2dOp`]), autograd does its own bookkeeping between the layers:
//! each layer's input gradient is summed into a fresh `zeros_like` of the activation (a
//! single-threaded pass of 28 MB for the first layer's output at batch 100), the ELU's gradient
//! is a separate op with its own buffer, and so on: 15 ms of a 212 ms backward pass, on one core
//! while the other waited. Here the activations between the layers stay inside the op (saved by
//! the forward pass for the backward pass), each gradient is multiplied by the ELU's in place,
//! and every layer's weight and bias gradients are written straight into one vector laid out as
//! the parameters are packed. The passes themselves are the layer op's ([`super::forward`],
//! [`super::backward`], [`super::input_grad`]), so the numbers are the same, bit for bit.

use std::sync::Mutex;

use candle_core::{CpuStorage, CustomOp2, Layout, Result, Shape, Storage, Tensor};

use super::backward::{elu_grad_in_place, weight_grad};
use super::geometry::{Dims, InputLayout};
use super::{forward, input_grad, slice};

/// One layer of a [`ConvStack`]: its weight's sizes (O, C, K, K) and its stride.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct StackLayer {
    /// The weight's sizes, (O, C, K, K).
    weight: (usize, usize, usize, usize),
    /// Stride, both directions.
    stride: usize,
}

impl StackLayer {
    fn weight_len(&self) -> usize {
        let (o, c, k, k2) = self.weight;
        o * c * k * k2
    }

    /// The weight then the bias.
    fn params_len(&self) -> usize {
        self.weight_len() + self.weight.0
    }
}

/// The stack: `x` (in `layout`) through every layer in turn, each written NHWC, with the
/// parameters packed as one vector, `[w₁ (O, C, K, K) flattened, b₁, w₂, b₂, ...]`.
#[derive(Debug)]
pub(super) struct ConvStack {
    layers: Vec<StackLayer>,
    layout: InputLayout,
    input_grad: bool,
    elu: bool,
    /// Whether the forward pass keeps the activations between the layers (the backward pass
    /// needs them; inference does not).
    keep: bool,
    /// The outputs of every layer but the last, from the forward pass.
    saved: Mutex<Vec<Vec<f32>>>,
}

impl ConvStack {
    /// The sizes of every layer's input, from the first (`x`, stored as `layout`).
    fn dims(&self, x: &[usize]) -> Result<Vec<Dims>> {
        let mut dims = Vec::with_capacity(self.layers.len());
        let (mut shape, mut layout) = (x.to_vec(), self.layout);
        for layer in &self.layers {
            let (o, c, k, k2) = layer.weight;
            let d = Dims::of(&shape, &[o, c, k, k2], layer.stride, layout)?;
            (shape, layout) = (vec![d.n, d.oh, d.ow, d.o], InputLayout::Nhwc);
            dims.push(d);
        }
        Ok(dims)
    }

    /// Each layer's weight and bias, as ranges of the packed parameters.
    fn param_ranges(&self) -> Vec<(std::ops::Range<usize>, std::ops::Range<usize>)> {
        let mut at = 0;
        self.layers
            .iter()
            .map(|l| {
                let (w, b) = (at..at + l.weight_len(), at + l.weight_len()..at + l.params_len());
                at = b.end;
                (w, b)
            })
            .collect()
    }

    fn params_len(&self) -> usize {
        self.layers.iter().map(StackLayer::params_len).sum()
    }
}

fn lock_error() -> candle_core::Error {
    candle_core::Error::Msg("conv2d stack: a thread panicked holding the activations".into())
}

/// The contiguous f32 data of a tensor's storage (held by `storage`, `t.storage_and_layout()`).
fn data<'a>(storage: &'a Storage, layout: &Layout) -> Result<&'a [f32]> {
    match storage {
        Storage::Cpu(cpu) => slice(cpu, layout),
        _ => candle_core::bail!("conv2d stack: CPU tensors only"),
    }
}

impl CustomOp2 for ConvStack {
    fn name(&self) -> &'static str {
        "pitwall-conv2d-stack"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let dims = self.dims(l1.dims())?;
        if l2.dims() != [self.params_len()] {
            candle_core::bail!(
                "conv2d stack: parameters {:?}, the layers take {}",
                l2.dims(),
                self.params_len()
            );
        }
        let params = slice(s2, l2)?;
        let mut outputs: Vec<Vec<f32>> = Vec::with_capacity(dims.len());
        for (d, (w, b)) in dims.iter().zip(self.param_ranges()) {
            let x = outputs.last().map_or(slice(s1, l1), |y| Ok(y.as_slice()))?;
            outputs.push(forward::forward(x, &params[w], &params[b], self.elu, d));
        }
        let y = outputs.pop().unwrap_or_default();
        if self.keep {
            *self.saved.lock().map_err(|_| lock_error())? = outputs;
        }
        let last = dims.last().map_or((0, 0, 0, 0), |d| (d.n, d.oh, d.ow, d.o));
        Ok((CpuStorage::F32(y), Shape::from(last)))
    }

    fn bwd(
        &self,
        x: &Tensor,
        params: &Tensor,
        y: &Tensor,
        dy: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let saved = self.saved.lock().map_err(|_| lock_error())?;
        let dims = self.dims(x.dims())?;
        if saved.len() + 1 != dims.len() {
            candle_core::bail!("conv2d stack: the forward pass kept no activations");
        }
        // Read in place: the input, the parameters and the last output are this op's own
        // arguments and result, contiguous and not written while the backward pass runs.
        let ((x_storage, x_layout), (p_storage, p_layout), (y_storage, y_layout)) =
            (x.storage_and_layout(), params.storage_and_layout(), y.storage_and_layout());
        let (x_data, params) = (data(&x_storage, x_layout)?, data(&p_storage, p_layout)?);
        let last_y = data(&y_storage, y_layout)?;
        // The output gradient, multiplied by each ELU's gradient in place on the way down.
        let mut g = dy.contiguous()?.flatten_all()?.to_vec1::<f32>()?;
        let mut dparams = vec![0.0f32; params.len()];
        let ranges = self.param_ranges();
        let mut dx = None;
        for (i, (d, (w, b))) in dims.iter().zip(ranges).enumerate().rev() {
            // Layer i's output: kept by the forward pass, or the op's result for the last.
            let out = saved.get(i).map_or(last_y, Vec::as_slice);
            let wants_dx = i > 0 || self.input_grad;
            // The first layer's gradient, when nothing else reads it, takes the ELU's
            // gradient inside the weight gradient (a pass saved).
            let fused_elu = self.elu && !wants_dx;
            if self.elu && !fused_elu {
                elu_grad_in_place(&mut g, out);
            }
            let elu_out = if fused_elu { Some(out) } else { None };
            let input = i.checked_sub(1).map_or(x_data, |before| saved[before].as_slice());
            let dw_db = weight_grad(input, &g, elu_out, d);
            dparams[w.start..b.end].copy_from_slice(&dw_db);
            if wants_dx {
                let next = input_grad::input_grad(&g, &params[w], d);
                if i == 0 {
                    dx = Some(next);
                } else {
                    g = next;
                }
            }
        }
        let dx = match dx {
            Some(dx) => Some(Tensor::from_vec(dx, x.shape(), x.device())?),
            None => None,
        };
        Ok((dx, Some(Tensor::from_vec(dparams, self.params_len(), x.device())?)))
    }
}

/// `x` (stored as `layout`) through the convolutions `layers` (weight (O, C, K, K), bias (O),
/// stride), each followed by ELU when `elu`, as one op: the last layer's output, (N, OH, OW,
/// O). `input_grad: false` leaves `x` without a gradient (a network's input). The same numbers
/// as [`super::conv2d_nhwc`] layer by layer.
pub fn conv2d_stack(
    x: &Tensor,
    layers: &[(&Tensor, &Tensor, usize)],
    layout: InputLayout,
    input_grad: bool,
    elu: bool,
) -> Result<Tensor> {
    let mut specs = Vec::with_capacity(layers.len());
    let mut pieces = Vec::with_capacity(2 * layers.len());
    for (i, (weight, bias, stride)) in layers.iter().enumerate() {
        let dims = weight.dims4()?;
        if bias.dims() != [dims.0] {
            candle_core::bail!(
                "conv2d stack: layer {i}: bias {:?} for weight {dims:?}",
                bias.dims()
            );
        }
        specs.push(StackLayer { weight: dims, stride: *stride });
        pieces.push(weight.flatten_all()?);
        pieces.push(bias.flatten_all()?);
    }
    if specs.is_empty() {
        candle_core::bail!("conv2d stack: no layers");
    }
    let params = Tensor::cat(&pieces, 0)?;
    // Autograd calls the backward pass whenever either argument takes part in a graph.
    let keep = params.track_op() || x.track_op();
    let op = ConvStack { layers: specs, layout, input_grad, elu, keep, saved: Mutex::default() };
    x.contiguous()?.apply_op2(&params, op)
}

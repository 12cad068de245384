//! A CPU convolution for PilotNet's layers (any shape, stride, no padding, f32) with its bias
//! and, optionally, the ELU after it fused in, as a candle custom op, so the network, the
//! trainer and autograd stay as they are.
//!
//! The op reads NCHW (the camera image) or NHWC and always writes NHWC: a position's channels
//! are then contiguous, which is what the next layer's kernels want, and only the last
//! layer's small output is turned back to NCHW for the dense head. Every pass is a GEMM whose
//! rows read the input in place through offset tables ([`geometry`]), computed by two register-
//! tiled micro-kernels with the output channels in vector lanes ([`kernel`]: AVX2 and FMA when
//! the CPU has them, detected at run time, portable loops otherwise):
//! - forward: `y[q][o] = elu(b[o] + Σ_r x[q, r] · w[o][r])` ([`forward`]);
//! - backward: `g = dy ⊙ elu'(y)` from the output alone (`elu'` is 1 above zero, `y + 1`
//!   below), then `db = Σ g`, `dW[o][r] = Σ_q x[q, r] · g[q][o]` ([`backward`]) and the input
//!   gradient, each input pixel's one GEMM row over the taps and channels that reach it
//!   ([`mod@input_grad`]).
//!
//! im2col plus a general GEMM (this op's first version) copied every patch of the input before
//! the GEMM packed it again; for the first layer that copy was half the GEMM's time. Fusing the
//! bias and the ELU matters too: candle's broadcast add, ELU and their backward passes each
//! sweep the (100, 24, 38, 78) activation of the first layer several times. Stock candle 0.11
//! computes the input gradient with a direct `conv_transpose2d` loop and the weight gradient
//! with a convolution whose "kernel" is the whole gradient image. The work is split across the
//! cores over output positions (one frame uses them all), each thread running single-threaded
//! kernels, so the op never oversubscribes. So that a core the host serves less, or a helper
//! that wakes late, does not hold the other waiting, the forward pass's threads claim its
//! output a few tiles at a time ([`mod@claimed`]), and on rayon's pool (training, evaluation) a
//! gradient's pass is cut into several runs per thread. The first layer's input (the camera
//! image) needs no gradient, and [`Conv2dOp::input_grad`] skips it.
//!
//! For training, [`conv2d_stack`] runs a whole backbone as one op with the same passes
//! ([`mod@stack`]): autograd's bookkeeping between the layers (a fresh zeroed gradient per
//! activation, summed into) kept a core waiting for 15 ms of a 312 ms training step, and the
//! one op trains 3-6 % more samples per second.

mod backward;
mod claimed;
mod forward;
mod frozen;
mod geometry;
mod input_grad;
mod stack;

use backward::{EluGrad, InputGrad, WeightGrad};
use candle_core::{CpuStorage, CustomOp3, Layout, Result, Shape, Tensor};
pub use frozen::FrozenConv;
use geometry::Dims;
pub use geometry::InputLayout;
pub use kernel::{KERNELS_VAR, simd_name};
// The micro-kernels, a crate of their own for their build settings (crates/kernels).
use pitwall_kernels as kernel;
pub use stack::conv2d_stack;

/// A convolution without padding or dilation, with its bias, and ELU (alpha 1) when asked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Conv2dOp {
    /// Stride, both directions.
    pub stride: usize,
    /// Whether the backward pass computes the input's gradient (not for the first layer).
    pub input_grad: bool,
    /// Whether ELU follows (fused into the op).
    pub elu: bool,
    /// How the input is stored (the output is always NHWC).
    pub layout: InputLayout,
}

/// The contiguous f32 data of a storage and its layout.
fn slice<'a>(storage: &'a CpuStorage, layout: &Layout) -> Result<&'a [f32]> {
    let data = storage.as_slice::<f32>()?;
    match layout.contiguous_offsets() {
        Some((start, end)) => Ok(&data[start..end]),
        None => candle_core::bail!("conv2d: the input must be contiguous"),
    }
}

impl CustomOp3 for Conv2dOp {
    fn name(&self) -> &'static str {
        "pitwall-conv2d"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let d = Dims::of(l1.dims(), l2.dims(), self.stride, self.layout)?;
        if l3.dims() != [d.o] {
            candle_core::bail!("conv2d: bias {:?} for {} output channels", l3.dims(), d.o);
        }
        let y = forward::forward(slice(s1, l1)?, slice(s2, l2)?, slice(s3, l3)?, self.elu, &d);
        Ok((CpuStorage::F32(y), Shape::from((d.n, d.oh, d.ow, d.o))))
    }

    fn bwd(
        &self,
        x: &Tensor,
        weight: &Tensor,
        _bias: &Tensor,
        y: &Tensor,
        dy: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let dy = dy.contiguous()?;
        let (stride, layout) = (self.stride, self.layout);
        if !self.input_grad {
            // Nothing but the weight gradient reads `g`: the ELU's gradient goes into it.
            let (dw, db) =
                weight_and_bias_grads(x, &dy, y, weight.dims4()?, stride, layout, self.elu)?;
            return Ok((None, Some(dw), Some(db)));
        }
        let g = if self.elu { dy.apply_op2_no_bwd(y, &EluGrad)? } else { dy };
        let op = InputGrad { stride, layout, x: x.dims4()? };
        let dx = g.apply_op2_no_bwd(weight, &op)?;
        let (dw, db) = weight_grad(x, &g, weight.dims4()?, stride, layout)?;
        Ok((Some(dx), Some(dw), Some(db)))
    }
}

/// `x` (stored as `layout` says) convolved with `weight (O, C, K, K)` at `stride`, plus
/// `bias (O)`, then ELU when `elu`, as an (N, OH, OW, O) tensor. `input_grad: false` leaves `x`
/// without a gradient (a network's input).
pub fn conv2d_nhwc(
    x: &Tensor,
    weight: &Tensor,
    bias: &Tensor,
    stride: usize,
    layout: InputLayout,
    input_grad: bool,
    elu: bool,
) -> Result<Tensor> {
    let op = Conv2dOp { stride, input_grad, elu, layout };
    x.contiguous()?.apply_op3(&weight.contiguous()?, &bias.contiguous()?, op)
}

/// The weight and bias gradients of [`conv2d_nhwc`], from the gradient `g` (N, OH, OW, O)
/// of the convolution's output before any ELU (public for benchmarks: autograd calls it).
pub fn weight_grad(
    x: &Tensor,
    g: &Tensor,
    weight_dims: (usize, usize, usize, usize),
    stride: usize,
    layout: InputLayout,
) -> Result<(Tensor, Tensor)> {
    weight_and_bias_grads(x, g, g, weight_dims, stride, layout, false)
}

/// `(dW, db)` from `x` and the output gradient `g`; with `elu`, `g` is the gradient after the
/// ELU whose output is `y`.
fn weight_and_bias_grads(
    x: &Tensor,
    g: &Tensor,
    y: &Tensor,
    weight_dims: (usize, usize, usize, usize),
    stride: usize,
    layout: InputLayout,
    elu: bool,
) -> Result<(Tensor, Tensor)> {
    let op = WeightGrad { stride, layout, weight: weight_dims, elu };
    let both = x.contiguous()?.apply_op3_no_bwd(&g.contiguous()?, &y.contiguous()?, &op)?;
    let (o, c, k, k2) = weight_dims;
    let dw = both.narrow(0, 0, o * c * k * k2)?.reshape(weight_dims)?;
    Ok((dw, both.narrow(0, o * c * k * k2, o)?))
}

/// The input gradient of [`conv2d_nhwc`] alone (see [`weight_grad`]), in `layout`.
pub fn input_grad(
    g: &Tensor,
    weight: &Tensor,
    x_dims: (usize, usize, usize, usize),
    stride: usize,
    layout: InputLayout,
) -> Result<Tensor> {
    g.contiguous()?
        .apply_op2_no_bwd(&weight.contiguous()?, &InputGrad { stride, layout, x: x_dims })
}

/// `x (N, C, H, W)` convolved with `weight (O, C, K, K)` at `stride`, plus `bias (O)`, then
/// ELU when `elu`, as an (N, O, OH, OW) tensor: [`conv2d_nhwc`] in candle's layout.
pub fn conv2d(
    x: &Tensor,
    weight: &Tensor,
    bias: &Tensor,
    stride: usize,
    input_grad: bool,
    elu: bool,
) -> Result<Tensor> {
    conv2d_nhwc(x, weight, bias, stride, InputLayout::Nchw, input_grad, elu)?
        .permute((0, 3, 1, 2))?
        .contiguous()
}

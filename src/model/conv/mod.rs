//! A CPU convolution for PilotNet's layers (any shape, stride, no padding, f32, NCHW) with its
//! bias and, optionally, the ELU after it fused in, as a candle custom op, so the network, the
//! trainer and autograd stay as they are.
//!
//! All passes are im2col plus one GEMM per sample (the `gemm` crate candle itself uses, with
//! its runtime SIMD dispatch: AVX-512, AVX2/FMA or scalar):
//! - forward: `y_n = elu(W · col(x_n) + b)`, `W` as (O, C·K·K), `col(x_n)` as (C·K·K, OH·OW);
//! - backward: `g = dy ⊙ elu'(y)` from the output alone (`elu'` is 1 above zero, `y + 1`
//!   below), then `db = Σ g`, `dW = Σ_n g_n · col(x_n)ᵀ` (one partial sum per thread, then
//!   added) and `dx_n = col⁻¹(Wᵀ · g_n)` (col2im adds the overlapping patches back).
//!
//! Fusing the bias and the ELU matters as much as the GEMMs: candle's broadcast add, ELU and
//! their backward passes each sweep the (100, 24, 38, 78) activation of the first layer several
//! times, which cost more than the convolution itself.
//!
//! Stock candle 0.11 computes the input gradient with a direct `conv_transpose2d` loop and the
//! weight gradient with a convolution whose "kernel" is the whole gradient image; together
//! they were about 1.7 s of a 2.6 s training step at batch 100. The batch is split across the
//! cores, each running single-threaded GEMMs, so the op never oversubscribes. The first
//! layer's input (the camera image) needs no gradient, and [`Conv2dOp::input_grad`] skips it.

mod backward;

use backward::{BiasGrad, EluGrad, InputGrad, WeightGrad};
use candle_core::{CpuStorage, CustomOp3, Layout, Result, Shape, Tensor};

/// A convolution without padding or dilation, with its bias, and ELU (alpha 1) when asked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Conv2dOp {
    /// Stride, both directions.
    pub stride: usize,
    /// Whether the backward pass computes the input's gradient (not for the first layer).
    pub input_grad: bool,
    /// Whether ELU follows (fused into the op).
    pub elu: bool,
}

/// Sizes of one convolution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Dims {
    n: usize,
    c: usize,
    h: usize,
    w: usize,
    o: usize,
    k: usize,
    s: usize,
    oh: usize,
    ow: usize,
}

impl Dims {
    fn of(x: &[usize], weight: &[usize], s: usize) -> Result<Self> {
        let (&[n, c, h, w], &[o, wc, k, k2]) = (x, weight) else {
            candle_core::bail!("conv2d: input {x:?} and weight {weight:?} must both be 4-d");
        };
        if wc != c || k != k2 || k == 0 || s == 0 || h < k || w < k {
            candle_core::bail!("conv2d: input {x:?} does not fit weight {weight:?} at stride {s}");
        }
        Ok(Self { n, c, h, w, o, k, s, oh: (h - k) / s + 1, ow: (w - k) / s + 1 })
    }

    /// Rows of a column matrix: C·K·K.
    fn patch(&self) -> usize {
        self.c * self.k * self.k
    }

    /// Columns of a column matrix: OH·OW.
    fn positions(&self) -> usize {
        self.oh * self.ow
    }
}

/// The contiguous f32 data of a storage and its layout.
fn slice<'a>(storage: &'a CpuStorage, layout: &Layout) -> Result<&'a [f32]> {
    let data = storage.as_slice::<f32>()?;
    match layout.contiguous_offsets() {
        Some((start, end)) => Ok(&data[start..end]),
        None => candle_core::bail!("conv2d: the input must be contiguous"),
    }
}

/// One sample's patches as a (C·K·K, OH·OW) row-major matrix.
fn im2col(x: &[f32], d: &Dims, col: &mut [f32]) {
    let positions = d.positions();
    for c in 0..d.c {
        let plane = &x[c * d.h * d.w..(c + 1) * d.h * d.w];
        for ky in 0..d.k {
            for kx in 0..d.k {
                let row = ((c * d.k + ky) * d.k + kx) * positions;
                let out = &mut col[row..row + positions];
                for oy in 0..d.oh {
                    let src = &plane[(oy * d.s + ky) * d.w + kx..];
                    let dst = &mut out[oy * d.ow..(oy + 1) * d.ow];
                    if d.s == 1 {
                        dst.copy_from_slice(&src[..d.ow]);
                    } else {
                        // An iterator, not `src[ox * s]`: no bounds check per element (the
                        // gather was half the GEMM's time for a single frame).
                        for (v, x) in dst.iter_mut().zip(src.iter().step_by(d.s)) {
                            *v = *x;
                        }
                    }
                }
            }
        }
    }
}

/// Adds a (C·K·K, OH·OW) column matrix back into one sample's input gradient.
fn col2im(col: &[f32], d: &Dims, dx: &mut [f32]) {
    let positions = d.positions();
    for c in 0..d.c {
        let plane = &mut dx[c * d.h * d.w..(c + 1) * d.h * d.w];
        for ky in 0..d.k {
            for kx in 0..d.k {
                let row = ((c * d.k + ky) * d.k + kx) * positions;
                let src = &col[row..row + positions];
                for oy in 0..d.oh {
                    let base = (oy * d.s + ky) * d.w + kx;
                    for (ox, v) in src[oy * d.ow..(oy + 1) * d.ow].iter().enumerate() {
                        plane[base + ox * d.s] += *v;
                    }
                }
            }
        }
    }
}

/// `dst (m x n) = a (m x k) · b (k x n)`, all row-major unless `*_t` says the operand is stored
/// transposed; `accumulate` adds to `dst` instead of overwriting it.
#[expect(unsafe_code, reason = "the gemm crate's entry point takes raw pointers and strides")]
fn matmul(
    dst: &mut [f32],
    a: &[f32],
    a_t: bool,
    b: &[f32],
    b_t: bool,
    (m, k, n): (usize, usize, usize),
    accumulate: bool,
) {
    debug_assert!(dst.len() >= m * n && a.len() >= m * k && b.len() >= k * n);
    let (a_rs, a_cs) = if a_t { (1, m as isize) } else { (k as isize, 1) };
    let (b_rs, b_cs) = if b_t { (1, k as isize) } else { (n as isize, 1) };
    // SAFETY: the slices hold at least the m x k, k x n and m x n elements the strides above
    // address (checked in debug builds), `dst` is borrowed mutably so nothing aliases it, and
    // the pointers stay valid for the call.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            1,
            n as isize,
            accumulate,
            a.as_ptr(),
            a_cs,
            a_rs,
            b.as_ptr(),
            b_cs,
            b_rs,
            1.0,
            1.0,
            false,
            false,
            false,
            // The batch is already split across the cores; a single frame measured faster
            // (4.5 ms against 5.0 ms for the whole network) without GEMM threads too.
            gemm::Parallelism::None,
        );
    }
}

/// Threads to split a batch of `n` across.
fn threads_for(n: usize) -> usize {
    std::thread::available_parallelism().map_or(1, std::num::NonZero::get).min(n).max(1)
}

/// Runs `work(first_sample, chunk)` on `out` split into per-thread runs of whole samples of
/// `per_sample` elements each.
fn per_sample_chunks(
    out: &mut [f32],
    per_sample: usize,
    n: usize,
    work: impl Fn(usize, &mut [f32]) + Sync,
) {
    let threads = threads_for(n);
    let samples_per_thread = n.div_ceil(threads);
    std::thread::scope(|scope| {
        for (t, chunk) in out.chunks_mut(samples_per_thread * per_sample).enumerate() {
            let work = &work;
            scope.spawn(move || work(t * samples_per_thread, chunk));
        }
    });
}

fn forward(x: &[f32], weight: &[f32], bias: &[f32], elu: bool, d: &Dims) -> Vec<f32> {
    let (patch, positions) = (d.patch(), d.positions());
    let mut y = vec![0.0f32; d.n * d.o * positions];
    let in_sample = d.c * d.h * d.w;
    let out_sample = d.o * positions;
    per_sample_chunks(&mut y, out_sample, d.n, |first, chunk| {
        let mut col = vec![0.0f32; patch * positions];
        for (i, out) in chunk.chunks_mut(out_sample).enumerate() {
            let n = first + i;
            im2col(&x[n * in_sample..(n + 1) * in_sample], d, &mut col);
            matmul(out, weight, false, &col, false, (d.o, patch, positions), false);
            for (row, &b) in out.chunks_mut(positions).zip(bias) {
                if elu {
                    bias_elu(row, b);
                } else {
                    for v in row {
                        *v += b;
                    }
                }
            }
        }
    });
    y
}

/// `v = elu(v + b)` over a row, branch-free so that it vectorises: libm's `expm1f`, one call
/// per negative value, cost a third of the GEMM's time in a single-frame forward pass.
fn bias_elu(row: &mut [f32], b: f32) {
    for v in row {
        let z = *v + b;
        let e = exp_neg(z.min(0.0)) - 1.0;
        *v = if z < 0.0 { e } else { z };
    }
}

/// `exp(z)` for `z <= 0`, relative error below 3e-7: `z = i·ln 2 + r` with `i` an integer
/// (Cody and Waite's two-part ln 2, so `r` keeps its precision for large `|z|`) and `|r| <=
/// ln(2)/2`, `exp(r)` from its degree-6 Taylor polynomial (remainder at most `0.347^7 / 7!` =
/// 1.2e-7), and `2^i` built in the exponent bits. Below -87 it returns 0 (ELU's `exp(z) - 1` is
/// then -1 to f32 precision).
#[inline]
fn exp_neg(z: f32) -> f32 {
    // ln 2 = LN2_HI + LN2_LO; LN2_HI has 16 significant bits, so i * LN2_HI is exact.
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    // Rounding by adding 1.5·2^23 leaves i in the low mantissa bits: no `round` (a libm call
    // without SSE4.1) and no float-to-int conversion, so the loop stays in vector registers.
    const SHIFT: f32 = 12_582_912.0;
    let shifted = z.max(-87.0) * std::f32::consts::LOG2_E + SHIFT;
    let i = shifted - SHIFT;
    let r = (z - i * LN2_HI) - i * LN2_LO;
    let p = 1.0
        + r * (1.0
            + r * (1.0 / 2.0
                + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
    // i is in [-126, 0]: 2^i is the float with exponent bits i + 127.
    let i_bits = shifted.to_bits().wrapping_sub(SHIFT.to_bits());
    let scale = f32::from_bits(i_bits.wrapping_add(127) << 23);
    if z < -87.0 { 0.0 } else { p * scale }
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
        let d = Dims::of(l1.dims(), l2.dims(), self.stride)?;
        if l3.dims() != [d.o] {
            candle_core::bail!("conv2d: bias {:?} for {} output channels", l3.dims(), d.o);
        }
        let y = forward(slice(s1, l1)?, slice(s2, l2)?, slice(s3, l3)?, self.elu, &d);
        Ok((CpuStorage::F32(y), Shape::from((d.n, d.o, d.oh, d.ow))))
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
        let g = if self.elu { dy.apply_op2_no_bwd(y, &EluGrad)? } else { dy };
        let dx = if self.input_grad {
            Some(g.apply_op2_no_bwd(weight, &InputGrad { stride: self.stride, x: x.dims4()? })?)
        } else {
            None
        };
        let dw =
            x.apply_op2_no_bwd(&g, &WeightGrad { stride: self.stride, weight: weight.dims4()? })?;
        let db = g.apply_op1_no_bwd(&BiasGrad)?;
        Ok((dx, Some(dw), Some(db)))
    }
}

/// `x (N, C, H, W)` convolved with `weight (O, C, K, K)` at `stride`, plus `bias (O)`, then
/// ELU when `elu`. `input_grad: false` leaves `x` without a gradient (a network's input).
pub fn conv2d(
    x: &Tensor,
    weight: &Tensor,
    bias: &Tensor,
    stride: usize,
    input_grad: bool,
    elu: bool,
) -> Result<Tensor> {
    let op = Conv2dOp { stride, input_grad, elu };
    x.contiguous()?.apply_op3(&weight.contiguous()?, &bias.contiguous()?, op)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fast_exp_matches_libm_to_its_documented_error_over_the_elu_range() {
        let mut worst: f64 = 0.0;
        for i in 0..=870_000 {
            let z = -(i as f32) * 1e-4;
            let exact = f64::from(z).exp();
            let rel = ((f64::from(exp_neg(z)) - exact) / exact).abs();
            worst = worst.max(rel);
        }
        assert!(worst < 3e-7, "worst relative error {worst:e}");
        assert_eq!(exp_neg(-100.0), 0.0);
        assert_eq!(exp_neg(0.0), 1.0);
        let mut row = [-1.0f32, 0.5, -20.0, 0.0];
        bias_elu(&mut row, 0.25);
        let want = [(-0.75f32).exp_m1(), 0.75, (-19.75f32).exp_m1(), 0.25];
        for (got, want) in row.iter().zip(want) {
            assert!((got - want).abs() < 1e-6, "{row:?}");
        }
    }
}

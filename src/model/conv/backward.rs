//! The backward passes of [`super::Conv2dOp`]: the ELU's gradient from its output, the bias
//! gradient, and the input and weight gradients (GEMMs per sample, the batch split across the
//! cores), each a candle op without a backward of its own.

use candle_core::{CpuStorage, CustomOp1, CustomOp2, Layout, Result, Shape};

use super::{Dims, col2im, im2col, matmul, per_sample_chunks, slice, threads_for};

fn input_grad(dy: &[f32], weight: &[f32], d: &Dims) -> Vec<f32> {
    let (patch, positions) = (d.patch(), d.positions());
    let in_sample = d.c * d.h * d.w;
    let out_sample = d.o * positions;
    let mut dx = vec![0.0f32; d.n * in_sample];
    per_sample_chunks(&mut dx, in_sample, d.n, |first, chunk| {
        let mut col = vec![0.0f32; patch * positions];
        for (i, dx_n) in chunk.chunks_mut(in_sample).enumerate() {
            let n = first + i;
            let dy_n = &dy[n * out_sample..(n + 1) * out_sample];
            // Wᵀ (patch x o) · dy_n (o x positions).
            matmul(&mut col, weight, true, dy_n, false, (patch, d.o, positions), false);
            col2im(&col, d, dx_n);
        }
    });
    dx
}

fn weight_grad(x: &[f32], dy: &[f32], d: &Dims) -> Vec<f32> {
    let (patch, positions) = (d.patch(), d.positions());
    let in_sample = d.c * d.h * d.w;
    let out_sample = d.o * positions;
    let threads = threads_for(d.n);
    let per_thread = d.n.div_ceil(threads);
    let mut partial = vec![0.0f32; threads * d.o * patch];
    std::thread::scope(|scope| {
        for (t, dw) in partial.chunks_mut(d.o * patch).enumerate() {
            scope.spawn(move || {
                let mut col = vec![0.0f32; patch * positions];
                for n in t * per_thread..((t + 1) * per_thread).min(d.n) {
                    im2col(&x[n * in_sample..(n + 1) * in_sample], d, &mut col);
                    let dy_n = &dy[n * out_sample..(n + 1) * out_sample];
                    // dy_n (o x positions) · colᵀ (positions x patch), summed over samples.
                    let first = n == t * per_thread;
                    matmul(dw, dy_n, false, &col, true, (d.o, positions, patch), !first);
                }
            });
        }
    });
    let (first, rest) = partial.split_at_mut(d.o * patch);
    for other in rest.chunks(d.o * patch) {
        for (a, b) in first.iter_mut().zip(other) {
            *a += *b;
        }
    }
    partial.truncate(d.o * patch);
    partial
}

/// `(dy, y) -> dy ⊙ elu'(y)`, from the ELU's output: 1 where it is positive, `y + 1` (that is
/// `eˣ`) where it is not.
pub(super) struct EluGrad;

impl CustomOp2 for EluGrad {
    fn name(&self) -> &'static str {
        "pitwall-elu-grad"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (dy, y) = (slice(s1, l1)?, slice(s2, l2)?);
        if dy.len() != y.len() {
            candle_core::bail!("elu gradient: {:?} against {:?}", l1.dims(), l2.dims());
        }
        let g = dy.iter().zip(y).map(|(d, y)| if *y > 0.0 { *d } else { d * (y + 1.0) }).collect();
        Ok((CpuStorage::F32(g), l1.shape().clone()))
    }
}

/// `(N, O, OH, OW) -> (O)`: the sum over everything but the channel.
pub(super) struct BiasGrad;

impl CustomOp1 for BiasGrad {
    fn name(&self) -> &'static str {
        "pitwall-conv2d-bias-grad"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let (n, o, h, w) = layout.shape().dims4()?;
        let g = slice(storage, layout)?;
        let mut db = vec![0.0f32; o];
        for sample in g.chunks(o * h * w).take(n) {
            for (sum, row) in db.iter_mut().zip(sample.chunks(h * w)) {
                *sum += row.iter().sum::<f32>();
            }
        }
        Ok((CpuStorage::F32(db), Shape::from(o)))
    }
}

/// `(dy, weight) -> dx`.
pub(super) struct InputGrad {
    pub(super) stride: usize,
    pub(super) x: (usize, usize, usize, usize),
}

impl CustomOp2 for InputGrad {
    fn name(&self) -> &'static str {
        "pitwall-conv2d-input-grad"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (n, c, h, w) = self.x;
        let d = Dims::of(&[n, c, h, w], l2.dims(), self.stride)?;
        if l1.dims() != [d.n, d.o, d.oh, d.ow] {
            candle_core::bail!("conv2d input gradient: dy is {:?}", l1.dims());
        }
        let dx = input_grad(slice(s1, l1)?, slice(s2, l2)?, &d);
        Ok((CpuStorage::F32(dx), Shape::from(self.x)))
    }
}

/// `(x, dy) -> dW`.
pub(super) struct WeightGrad {
    pub(super) stride: usize,
    pub(super) weight: (usize, usize, usize, usize),
}

impl CustomOp2 for WeightGrad {
    fn name(&self) -> &'static str {
        "pitwall-conv2d-weight-grad"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let (o, c, k, k2) = self.weight;
        let d = Dims::of(l1.dims(), &[o, c, k, k2], self.stride)?;
        if l2.dims() != [d.n, d.o, d.oh, d.ow] {
            candle_core::bail!("conv2d weight gradient: dy is {:?}", l2.dims());
        }
        let dw = weight_grad(slice(s1, l1)?, slice(s2, l2)?, &d);
        Ok((CpuStorage::F32(dw), Shape::from(self.weight)))
    }
}

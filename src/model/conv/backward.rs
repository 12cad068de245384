//! The backward passes of [`super::Conv2dOp`], each a candle op without a backward of its own:
//! the ELU's gradient from its output, the weight and bias gradients together, and the input
//! gradient (computed in [`super::input_grad`]), built from the same two kernels as the forward
//! pass (no im2col, no col2im buffer).
//!
//! With `g` the output gradient after the ELU's, NHWC (`g[q][o]`),
//! `dW[o][r] = Σ_q x[row_base(q) + tap_offset(r)] · g[q][o]`: tiles of 6 reduction indices by
//! 8, 12 or 16 channels (or 3 by 24), summed into running sums in place over blocks of 512
//! positions, which each tile sweeps 64 positions at a time when the input is NHWC; the
//! batch's positions are split into parts fixed by their number (not by the thread
//! count), each part summed on its own and the parts added in order at the end, so the result
//! is the same bit for bit on any number of threads.

use candle_core::{CpuStorage, CustomOp2, CustomOp3, Layout, Result, Shape};

use super::forward::{tasks_for, units_per_piece, zeroed_split};
use super::geometry::{Block, Dims, InputLayout, mixed_blocks};
use super::kernel::{
    ColsTile, ColsTiles, LANES, MR, Offsets, Tile, cols_each, cols_tile, rows_per_tile,
};
use super::slice;

/// Output positions per block of the weight gradient: its gradient rows (at most 512 x 64
/// floats) are made once (ELU'd and padded where needed) and its bias gradient summed while
/// they are in cache. It also fixes how the positions are split into parts (see [`PARTS`]),
/// so it decides the sums' order: changing it changes the trained weights' last bits.
const POSITIONS_PER_BLOCK: usize = 512;

/// Positions every tile sweeps before the next tile takes them, when the input is NHWC. Each
/// position's patch row there starts a position's whole channel run further on, so each tile
/// reads a new cache line of the input per position; with 64 positions the lines and the
/// gradient rows (64 x 64 floats at most) stay in the L1 cache for all the tiles that read
/// them. In the layers of PilotNet after the first, 64 took 16-26 % less time than sweeping
/// the whole block of 512 (48 and 96 were within noise of it, 128 half way). An NCHW input
/// (the first layer) is read along its rows, which the hardware prefetches: there a tile
/// sweeps the whole block. The sums' order does not depend on this: each tile's sums are
/// loaded, advanced over the positions in order and stored.
const POSITIONS_PER_PASS_NHWC: usize = 64;

/// The most parts the weight gradient's positions are split into, each summed on its own (and
/// so the most threads it uses). A fixed split keeps a seeded training run the same on any
/// core count; each part costs one (patch + 1) x O buffer, at most 110 kB for PilotNet.
const PARTS: usize = 16;

/// `dW` (O, C, K, K) followed by `db` (O), in one vector: the bias gradient is summed from
/// each block's gradient rows while they are in cache for the weight gradient (a pass over
/// them saved).
/// With `elu_out`, `g` is the gradient after the ELU and the ELU's gradient is applied here,
/// row by row (for the first layer, whose `g` nothing else reads: a pass over 7 million values
/// and their buffer saved).
pub(super) fn weight_grad(x: &[f32], g: &[f32], elu_out: Option<&[f32]>, d: &Dims) -> Vec<f32> {
    let per_pass = match d.layout {
        InputLayout::Nhwc => POSITIONS_PER_PASS_NHWC,
        InputLayout::Nchw => POSITIONS_PER_BLOCK,
    };
    weight_grad_in_passes(x, g, elu_out, d, per_pass)
}

/// [`weight_grad`] with each tile sweeping `per_pass` positions at a time.
fn weight_grad_in_passes(
    x: &[f32],
    g: &[f32],
    elu_out: Option<&[f32]>,
    d: &Dims,
    per_pass: usize,
) -> Vec<f32> {
    let (o, patch, rows) = (d.o, d.patch(), d.rows());
    // Each block tiles the reduction on its own, so blocks may differ in rows per tile.
    let out_blocks = mixed_blocks(0, o);
    let padded = out_blocks.last().map_or(0, |b| b.start + b.width);
    let direct = elu_out.is_none() && padded == o;
    // The positions are split into parts by their number alone, each part summed on its own
    // and the parts added in order, so the sums do not depend on how many threads share them.
    let parts = rows.div_ceil(POSITIONS_PER_BLOCK).clamp(1, PARTS);
    let per_part = rows.div_ceil(parts);
    let parts_per_task = parts.div_ceil(tasks_for(rows * patch * o, parts));
    // One (patch + 1) x o partial sum per part: row r holding dW[..][r], then db.
    let per_sum = (patch + 1) * o;
    let mut partial = vec![0.0f32; parts * per_sum];
    let taps = d.tap_offsets();
    let plans: Vec<BlockPlan> = out_blocks.iter().map(|&b| BlockPlan::new(b, &taps, o)).collect();
    rayon::in_place_scope(|scope| {
        for (t, sums) in partial.chunks_mut(parts_per_task * per_sum).enumerate() {
            let plans = &plans;
            scope.spawn(move |_| {
                let mut block_g =
                    vec![0.0f32; if direct { 0 } else { POSITIONS_PER_BLOCK * padded }];
                let mut tile: Tile = [[0.0; LANES]; MR];
                for (k, sum) in sums.chunks_mut(per_sum).enumerate() {
                    let part = t * parts_per_task + k;
                    let end = ((part + 1) * per_part).min(rows);
                    for first in (part * per_part..end).step_by(POSITIONS_PER_BLOCK) {
                        let last = (first + POSITIONS_PER_BLOCK).min(end);
                        // The gradient rows the tiles read: `g` itself where its rows need no
                        // padding and no ELU (a copy of every row saved), else padded rows, so a
                        // block's last lanes read zeros, not the next row.
                        let (gb, g_stride) = if direct {
                            (&g[first * o..last * o], o)
                        } else {
                            for (q, row) in (first..last).zip(block_g.chunks_mut(padded)) {
                                let g_row = &g[q * o..(q + 1) * o];
                                match elu_out {
                                    Some(y) => {
                                        let y_row = &y[q * o..(q + 1) * o];
                                        for ((v, dy), y) in row.iter_mut().zip(g_row).zip(y_row) {
                                            *v = elu_grad(*dy, *y);
                                        }
                                    }
                                    None => row[..o].copy_from_slice(g_row),
                                }
                            }
                            (&block_g[..(last - first) * padded], padded)
                        };
                        // The bias gradient, from the rows the tiles are about to read.
                        for row in gb.chunks_exact(g_stride) {
                            for (db, v) in sum[patch * o..].iter_mut().zip(&row[..o]) {
                                *db += *v;
                            }
                        }
                        for pass in (first..last).step_by(per_pass) {
                            let pass_end = (pass + per_pass).min(last);
                            let bases = d.row_bases(pass).take(pass_end - pass).map(|b| b as u32);
                            let bases = Offsets::new(bases.collect());
                            let gs = &gb[(pass - first) * g_stride..];
                            for plan in plans {
                                let gs = (&gs[plan.block.start..], g_stride);
                                plan.accumulate((x, &bases, gs), (&mut *sum, o), &mut tile);
                            }
                        }
                    }
                }
            });
        }
    });
    let (total, rest) = partial.split_at_mut(per_sum);
    for other in rest.chunks(per_sum) {
        for (a, b) in total.iter_mut().zip(other) {
            *a += *b;
        }
    }
    let mut dw = vec![0.0f32; o * patch + o];
    for r in 0..patch {
        let wi = d.weight_index(r);
        for (oc, v) in total[r * o..(r + 1) * o].iter().enumerate() {
            dw[oc * patch + wi] = *v;
        }
    }
    dw[o * patch..].copy_from_slice(&total[patch * o..]);
    dw
}

/// One block of output channels' tiles over the patch: the tiles of whole rows and lanes, run
/// by one kernel call per block of positions, and the rest (the patch's last rows, or a block
/// with lanes past `o`), run through a copy.
struct BlockPlan {
    block: Block,
    whole: ColsTiles,
    partial: Vec<PartialTile>,
}

/// A tile of `valid` patch rows from `r0` whose sums are copied in and out: rows or lanes of it
/// lie past the sums'.
struct PartialTile {
    r0: usize,
    valid: usize,
    offs: [usize; MR],
}

impl BlockPlan {
    fn new(block: Block, taps: &[u32], o: usize) -> Self {
        let (patch, mr) = (taps.len(), rows_per_tile(block.width));
        let (mut whole, mut partial) = (Vec::new(), Vec::new());
        for r0 in (0..patch).step_by(mr) {
            let valid = (patch - r0).min(mr);
            let offs = std::array::from_fn(|i| taps[r0 + i.min(valid - 1)] as usize);
            if valid == mr && block.valid == block.width {
                let rows = std::array::from_fn(|i| (r0 + i) * o + block.start);
                whole.push(ColsTile { offs, rows });
            } else {
                partial.push(PartialTile { r0, valid, offs });
            }
        }
        Self { block, whole: ColsTiles::new(block.width, whole), partial }
    }

    /// Every tile's sums in `sum` (row `r` of the patch at `r·o`) advanced over the positions
    /// `bases`, whose gradient rows start at `g` (this block's first lane).
    fn accumulate(
        &self,
        (x, bases, g): (&[f32], &Offsets, (&[f32], usize)),
        (sum, o): (&mut [f32], usize),
        tile: &mut Tile,
    ) {
        let b = self.block;
        cols_each(x, bases, &self.whole, g, sum);
        for &PartialTile { r0, valid, offs } in &self.partial {
            for (i, values) in tile.iter_mut().enumerate() {
                values.fill(0.0);
                if i < valid {
                    let at = (r0 + i) * o + b.start;
                    values[..b.valid].copy_from_slice(&sum[at..at + b.valid]);
                }
            }
            cols_tile(b.width, x, bases, &offs, g, tile);
            for (i, values) in tile.iter().take(valid).enumerate() {
                let at = (r0 + i) * o + b.start;
                sum[at..at + b.valid].copy_from_slice(&values[..b.valid]);
            }
        }
    }
}

/// `dy · elu'` at an ELU output `y`.
#[inline]
fn elu_grad(dy: f32, y: f32) -> f32 {
    if y > 0.0 { dy } else { dy * (y + 1.0) }
}

/// `g = g ⊙ elu'(y)` in place, on every core (a pass over the second layer's output of 2.3
/// million values at batch 100).
pub(super) fn elu_grad_in_place(g: &mut [f32], y: &[f32]) {
    let apply = |g: &mut [f32], y: &[f32]| {
        for (g, y) in g.iter_mut().zip(y) {
            *g = elu_grad(*g, *y);
        }
    };
    let per_task = g.len().div_ceil(tasks_for(g.len() * 4, g.len())).max(1);
    rayon::in_place_scope(|scope| {
        let mut pieces = g.chunks_mut(per_task).zip(y.chunks(per_task)).peekable();
        while let Some((g, y)) = pieces.next() {
            // The last piece on the calling thread.
            if pieces.peek().is_none() {
                apply(g, y);
            } else {
                scope.spawn(move |_| apply(g, y));
            }
        }
    });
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
        // An elementwise pass over up to 7 million values (the first layer's output at batch
        // 100): on every core.
        let tasks = tasks_for(dy.len() * 4, dy.len());
        let g = zeroed_split(dy.len(), 1, tasks, units_per_piece(1), |first, chunk| {
            let (dy, y) = (&dy[first..first + chunk.len()], &y[first..first + chunk.len()]);
            for ((g, d), y) in chunk.iter_mut().zip(dy).zip(y) {
                *g = elu_grad(*d, *y);
            }
        });
        Ok((CpuStorage::F32(g), l1.shape().clone()))
    }
}

/// `(g, weight) -> dx`, in the input's layout.
pub(super) struct InputGrad {
    pub(super) stride: usize,
    pub(super) layout: InputLayout,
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
        let (a, b, c, e) = self.x;
        let d = Dims::of(&[a, b, c, e], l2.dims(), self.stride, self.layout)?;
        if l1.dims() != [d.n, d.oh, d.ow, d.o] {
            candle_core::bail!("conv2d input gradient: the output gradient is {:?}", l1.dims());
        }
        let dx = super::input_grad::input_grad(slice(s1, l1)?, slice(s2, l2)?, &d);
        Ok((CpuStorage::F32(dx), Shape::from(self.x)))
    }
}

/// `(x, g, y) -> (dW, db)` as one (O·C·K·K + O) vector; with `elu`, `g` is the gradient
/// after the ELU whose output is `y` (else `y` is not read).
pub(super) struct WeightGrad {
    pub(super) stride: usize,
    pub(super) layout: InputLayout,
    pub(super) weight: (usize, usize, usize, usize),
    pub(super) elu: bool,
}

impl CustomOp3 for WeightGrad {
    fn name(&self) -> &'static str {
        "pitwall-conv2d-weight-grad"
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
        let (o, c, k, k2) = self.weight;
        let d = Dims::of(l1.dims(), &[o, c, k, k2], self.stride, self.layout)?;
        if l2.dims() != [d.n, d.oh, d.ow, d.o] || (self.elu && l3.dims() != l2.dims()) {
            candle_core::bail!(
                "conv2d weight gradient: the output gradient is {:?}, the output {:?}",
                l2.dims(),
                l3.dims()
            );
        }
        let y = if self.elu { Some(slice(s3, l3)?) } else { None };
        let dw_db = weight_grad(slice(s1, l1)?, slice(s2, l2)?, y, &d);
        Ok((CpuStorage::F32(dw_db), Shape::from(o * c * k * k2 + o)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(n: usize, seed: u32) -> Vec<f32> {
        (0..n as u32)
            .map(|i| ((i.wrapping_mul(2_654_435_761) ^ seed) % 2001) as f32 / 1000.0 - 1.0)
            .collect()
    }

    /// However many positions a tile sweeps at a time, every sum is advanced over the positions
    /// in the same order: the same bits, for both layouts, with and without the ELU, for blocks
    /// of whole tiles and of partial rows and lanes, over several blocks of positions.
    #[test]
    fn the_sums_do_not_depend_on_the_positions_per_pass() {
        // (n, c, h, w, o, k, s): 972 and 1,083 positions, patches of 45 and 75 rows, 36 and 20
        // output channels (24 + 12 lanes; 16 + 8 with 4 lanes past o).
        let cases = [(3, 5, 20, 20, 36, 3, 1), (3, 3, 43, 43, 20, 5, 2)];
        for (n, c, h, w, o, k, s) in cases {
            for layout in [InputLayout::Nhwc, InputLayout::Nchw] {
                let x_dims = match layout {
                    InputLayout::Nhwc => [n, h, w, c],
                    InputLayout::Nchw => [n, c, h, w],
                };
                let d = Dims::of(&x_dims, &[o, c, k, k], s, layout).expect("valid sizes");
                let x = values(n * c * h * w, 1);
                let g = values(d.rows() * o, 2);
                let y = values(d.rows() * o, 3);
                for elu_out in [None, Some(y.as_slice())] {
                    let whole = weight_grad_in_passes(&x, &g, elu_out, &d, POSITIONS_PER_BLOCK);
                    assert!(whole.iter().any(|v| *v != 0.0));
                    for per_pass in [1, 7, 64, 100] {
                        let passes = weight_grad_in_passes(&x, &g, elu_out, &d, per_pass);
                        let same =
                            whole.iter().zip(&passes).all(|(a, b)| a.to_bits() == b.to_bits());
                        assert!(
                            same,
                            "{layout:?} o {o}, elu {}, {per_pass} a pass",
                            elu_out.is_some()
                        );
                    }
                }
            }
        }
    }
}

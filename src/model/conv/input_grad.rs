//! The input gradient of the convolution, `dx[y][x][c] = Σ g[oy][ox][o] · w[o][c][ky][kx]` over
//! the output positions and kernel taps with `(y, x) = (oy·s + ky, ox·s + kx)`.
//!
//! NHWC (every layer after the first) gathers: an input pixel's gradient is a GEMM row whose
//! reduction runs over the taps that reach it and the output channels, with the input channels
//! in vector lanes, written once straight from the registers. With stride `s` the pixels fall
//! into `s²` classes (`y mod s`, `x mod s`); within a class every pixel is reached by the same
//! taps (`ky ≡ y`, `kx ≡ x` mod `s`), so one weight panel and one table of offsets into the
//! output gradient serve the class. Rows near the top and bottom take only the taps whose
//! output row exists; left and right, the output gradient is padded with zero columns, so a
//! tile of neighbouring pixels shares one table. A class's reduction is
//! `⌈k/s⌉² · O` long (324 for the second layer), where scattering each output position's
//! patch back (`O` = 36 long, then a read-modify-write of the input gradient) spent a third of
//! its time outside the multiply-adds.
//!
//! NCHW (only the camera image, whose gradient the network never asks for) scatters: rows of
//! output positions by runs of reduction indices that are contiguous in memory, added back
//! into the input gradient row by row.

use super::forward::{tasks_for, zeroed_split};
use super::geometry::{Block, Dims, InputLayout, contiguous_blocks, mixed_blocks, pack_transposed};
use super::kernel::{
    LANES, MR, Offsets, Tile, rows_per_tile, rows_tile, rows_tile_add, rows_write,
};

/// `dx` in the input's layout, from the output gradient `g` (N, OH, OW, O) and the weights.
pub(super) fn input_grad(g: &[f32], weight: &[f32], d: &Dims) -> Vec<f32> {
    match d.layout {
        InputLayout::Nhwc => gathered(g, weight, d),
        InputLayout::Nchw => scattered(g, weight, d),
    }
}

/// Kernel taps `≡ p (mod s)`: `p, p + s, ...` below `k`.
fn taps_of_class(p: usize, k: usize, s: usize) -> usize {
    if p < k { (k - p).div_ceil(s) } else { 0 }
}

/// The sizes of the zero-padded output gradient one sample is copied into.
struct Padded {
    /// Zero columns left of the output gradient: `⌈k/s⌉ - 1`.
    left: usize,
    /// Columns in all.
    width: usize,
}

impl Padded {
    fn of(d: &Dims) -> Self {
        let left = taps_of_class(0, d.k, d.s) - 1;
        // A pixel column b = x / s reads columns b - t (+ left) for t < ⌈k/s⌉.
        let width = left + d.ow.max((d.w - 1) / d.s + 1);
        Self { left, width }
    }

    fn len(&self, d: &Dims) -> usize {
        d.oh * self.width * d.o
    }
}

/// One class's weights for one block of input channels: row `(ty·tx_len + tx)·O + o` of the
/// panel holds `w[o][block.start + l][py + s·ty][px + s·tx]` in lane `l`, so the taps of a
/// range of `ty` are a contiguous range of the panel.
fn class_panel(
    weight: &[f32],
    d: &Dims,
    (py, px): (usize, usize),
    block: super::geometry::Block,
) -> Vec<f32> {
    let (ty_len, tx_len) = (taps_of_class(py, d.k, d.s), taps_of_class(px, d.k, d.s));
    let mut panel = vec![0.0f32; ty_len * tx_len * d.o * block.width];
    for ty in 0..ty_len {
        for tx in 0..tx_len {
            let (ky, kx) = (py + d.s * ty, px + d.s * tx);
            for o in 0..d.o {
                let row = ((ty * tx_len + tx) * d.o + o) * block.width;
                for l in 0..block.valid {
                    let c = block.start + l;
                    panel[row + l] = weight[((o * d.c + c) * d.k + ky) * d.k + kx];
                }
            }
        }
    }
    panel
}

/// The offsets into a padded sample of the output gradient for the taps `ty in lo..hi` (all
/// `tx < tx_len`) and every output channel, in the panel's order, from a row base at output row
/// `a - (hi - 1)` and column `b + left - (tx_len - 1)` (so every offset is non-negative).
fn class_taps(d: &Dims, pad: &Padded, (lo, hi): (usize, usize), tx_len: usize) -> Offsets {
    let mut taps = Vec::with_capacity((hi - lo) * tx_len * d.o);
    for ty in lo..hi {
        for tx in 0..tx_len {
            let at = ((hi - 1 - ty) * pad.width + (tx_len - 1 - tx)) * d.o;
            taps.extend((0..d.o).map(|o| (at + o) as u32));
        }
    }
    Offsets::new(taps)
}

/// One class of input pixels: its tap counts, a panel per block of input channels, and the
/// tap tables by range `lo..hi` of `ty`.
struct Class {
    py: usize,
    px: usize,
    ty_len: usize,
    tx_len: usize,
    panels: Vec<Vec<f32>>,
    taps: Vec<((usize, usize), Offsets)>,
}

/// The taps `ty` whose output row `a - ty` exists, for pixel row `a` of a class.
fn tap_rows(a: usize, ty_len: usize, oh: usize) -> (usize, usize) {
    ((a + 1).saturating_sub(oh), ty_len.min(a + 1))
}

/// One sample's gradient for one class of pixels. Pixel rows with the same taps form one run
/// of GEMM rows, tiled across row ends (the second layer's rows are 19 or 20 pixels: tiles of
/// 6 within a row wasted a fifth of the 16-lane tiles).
fn gather_class(
    class: &Class,
    padded: &[f32],
    pad: &Padded,
    dx: &mut [f32],
    blocks: &[Block],
    d: &Dims,
) {
    let Class { py, px, ty_len, tx_len, .. } = *class;
    let (s, o) = (d.s, d.o);
    let (row_len, rows_of_class) = ((d.w - 1 - px) / s + 1, (d.h - 1 - py) / s + 1);
    let zero = [0.0f32; LANES];
    let mut a0 = 0;
    while a0 < rows_of_class {
        let (lo, hi) = tap_rows(a0, ty_len, d.oh);
        let mut a1 = a0 + 1;
        while a1 < rows_of_class && tap_rows(a1, ty_len, d.oh) == (lo, hi) {
            a1 += 1;
        }
        let first = a0;
        a0 = a1;
        if lo >= hi {
            continue; // no output row reaches these pixels: their gradient stays zero
        }
        let Some((_, taps)) = class.taps.iter().find(|(range, _)| *range == (lo, hi)) else {
            continue;
        };
        // Pixel p of the run is (a, b) = (first + p / row_len, p % row_len): its row base in
        // the padded gradient, and where its channels go in dx; walked once, without divisions.
        let (mut a, mut b) = (first, 0);
        let mut next_pixel = || {
            let at = (
                ((a + 1 - hi) * pad.width + pad.left + 1 - tx_len + b) * o,
                ((a * s + py) * d.w + b * s + px) * d.c,
            );
            b += 1;
            if b == row_len {
                (a, b) = (a + 1, 0);
            }
            at
        };
        let count = (a1 - first) * row_len;
        let (src_rows, dst_rows): (Vec<usize>, Vec<usize>) =
            (0..count).map(|_| next_pixel()).unzip();
        for (block, panel) in blocks.iter().zip(&class.panels) {
            rows_write(
                block.width,
                padded,
                &src_rows,
                taps,
                &panel[lo * tx_len * o * block.width..],
                &zero,
                ((&mut dx[block.start..]).into(), &dst_rows),
                (block.valid, false),
            );
        }
    }
}

fn gathered(g: &[f32], weight: &[f32], d: &Dims) -> Vec<f32> {
    let (s, c) = (d.s, d.c);
    let pad = Padded::of(d);
    let blocks = mixed_blocks(0, c);
    let mut classes = Vec::new();
    for py in 0..s {
        for px in 0..s {
            let (ty_len, tx_len) = (taps_of_class(py, d.k, s), taps_of_class(px, d.k, s));
            if ty_len == 0 || tx_len == 0 {
                continue; // pixels no tap reaches: their gradient stays zero
            }
            let panels = blocks.iter().map(|b| class_panel(weight, d, (py, px), *b)).collect();
            let mut taps = Vec::new();
            for lo in 0..ty_len {
                for hi in lo + 1..=ty_len {
                    taps.push(((lo, hi), class_taps(d, &pad, (lo, hi), tx_len)));
                }
            }
            classes.push(Class { py, px, ty_len, tx_len, panels, taps });
        }
    }
    let in_sample = d.in_sample();
    let tasks = tasks_for(d.rows() * d.patch() * d.o, d.n);
    // A piece is one sample: its padded gradient (100 KB for the second layer) and its input
    // gradient (285 KB) stay in the L2 cache.
    zeroed_split(d.n * in_sample, in_sample, tasks, 1, |first_sample, chunk| {
        let mut padded = Vec::with_capacity(pad.len(d));
        for (n, dx) in (first_sample..).zip(chunk.chunks_mut(in_sample)) {
            // Each element written once: zero columns, the sample's rows, zero columns.
            padded.clear();
            let right = (pad.width - pad.left - d.ow) * d.o;
            for row in g[n * d.positions() * d.o..][..d.positions() * d.o].chunks_exact(d.ow * d.o)
            {
                padded.resize(padded.len() + pad.left * d.o, 0.0);
                padded.extend_from_slice(row);
                padded.resize(padded.len() + right, 0.0);
            }
            for class in &classes {
                gather_class(class, &padded, &pad, dx, &blocks, d);
            }
        }
    })
}

fn scattered(g: &[f32], weight: &[f32], d: &Dims) -> Vec<f32> {
    let (o, positions, in_sample) = (d.o, d.positions(), d.in_sample());
    let offsets = d.tap_offsets();
    let panels: Vec<_> = contiguous_blocks(&offsets)
        .into_iter()
        .map(|b| (b, pack_transposed(weight, d, b), offsets[b.start] as usize))
        .collect();
    // Every block has the same width class (see `contiguous_blocks`).
    let mr = rows_per_tile(panels[0].0.width);
    // Row q of the GEMM reads g[q·o + k] for k in 0..o.
    let taps = Offsets::new((0..o as u32).collect());
    let zero = [0.0f32; LANES];
    let tasks = tasks_for(d.rows() * d.patch() * o, d.n);
    // A piece is one sample (a first layer's output is 285 KB of it: in the L2 cache).
    zeroed_split(d.n * in_sample, in_sample, tasks, 1, |first_sample, chunk| {
        let origin = first_sample * in_sample;
        let (q0, count) = (first_sample * positions, chunk.len() / in_sample * positions);
        let mut tile: Tile = [[0.0; LANES]; MR];
        let mut row_bases = d.row_bases(q0);
        for start in (0..count).step_by(mr) {
            let valid = (count - start).min(mr);
            let q = |i: usize| q0 + start + i.min(valid - 1);
            let rows = std::array::from_fn(|i| q(i) * o);
            let mut bases = [0; MR];
            for base in bases.iter_mut().take(valid) {
                *base = row_bases.next().unwrap_or(origin) - origin;
            }
            for (b, panel, offset) in &panels {
                if b.valid == b.width {
                    let dst_rows = bases.map(|base| base + offset);
                    rows_tile_add(b.width, g, &rows, &taps, panel, chunk, &dst_rows, valid);
                    continue;
                }
                rows_tile(b.width, g, &rows, &taps, panel, &zero, &mut tile);
                // One row after the other: patches of neighbouring positions overlap.
                for (values, base) in tile.iter().zip(bases).take(valid) {
                    let dst = &mut chunk[base + offset..base + offset + b.valid];
                    for (acc, v) in dst.iter_mut().zip(values) {
                        *acc += *v;
                    }
                }
            }
        }
    })
}

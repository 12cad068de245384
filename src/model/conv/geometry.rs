//! Where the numbers of a convolution live: the sizes, the input layout, and the two tables
//! that turn a convolution into a GEMM without an im2col copy.
//!
//! Every output position `q` (sample and pixel, over the whole batch) is a GEMM row whose
//! patch starts at `row_base(q)` in the input; every reduction index `r` (a channel and a kernel
//! tap) is a column at `tap_offset(r)` from there. The patch element `(q, r)` is
//! `x[row_base(q) + tap_offset(r)]` in either layout, so the kernels read the input in place
//! and one code path serves NCHW (the camera image) and NHWC (everything after it).

use candle_core::Result;

/// How the input's four dimensions are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputLayout {
    /// (N, C, H, W): candle's and PyTorch's convention, the network's input.
    Nchw,
    /// (N, H, W, C): what the op writes, so channels are contiguous for the next layer.
    Nhwc,
}

/// Sizes of one convolution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Dims {
    pub n: usize,
    pub c: usize,
    pub h: usize,
    pub w: usize,
    pub o: usize,
    pub k: usize,
    pub s: usize,
    pub oh: usize,
    pub ow: usize,
    pub layout: InputLayout,
}

impl Dims {
    /// The sizes of `x` (dims in `layout`) convolved with an (O, C, K, K) `weight` at stride `s`.
    pub fn of(x: &[usize], weight: &[usize], s: usize, layout: InputLayout) -> Result<Self> {
        let (&[n, d1, d2, d3], &[o, wc, k, k2]) = (x, weight) else {
            candle_core::bail!("conv2d: input {x:?} and weight {weight:?} must both be 4-d");
        };
        let (c, h, w) = match layout {
            InputLayout::Nchw => (d1, d2, d3),
            InputLayout::Nhwc => (d3, d1, d2),
        };
        if wc != c || k != k2 || k == 0 || s == 0 || h < k || w < k || o == 0 {
            candle_core::bail!(
                "conv2d: input {x:?} ({layout:?}) does not fit weight {weight:?} at stride {s}"
            );
        }
        if n * c * h * w >= u32::MAX as usize {
            candle_core::bail!("conv2d: input {x:?} is too large (offsets are 32-bit)");
        }
        Ok(Self { n, c, h, w, o, k, s, oh: (h - k) / s + 1, ow: (w - k) / s + 1, layout })
    }

    /// Reduction length: C·K·K.
    pub fn patch(&self) -> usize {
        self.c * self.k * self.k
    }

    /// Output pixels per sample: OH·OW.
    pub fn positions(&self) -> usize {
        self.oh * self.ow
    }

    /// GEMM rows over the whole batch: N·OH·OW.
    pub fn rows(&self) -> usize {
        self.n * self.positions()
    }

    /// Input elements per sample.
    pub fn in_sample(&self) -> usize {
        self.c * self.h * self.w
    }

    /// Where row `q`'s patch starts in the input.
    #[cfg(test)]
    pub fn row_base(&self, q: usize) -> usize {
        let (n, p) = (q / self.positions(), q % self.positions());
        let (oy, ox) = (p / self.ow, p % self.ow);
        let pixel = match self.layout {
            InputLayout::Nchw => oy * self.s * self.w + ox * self.s,
            InputLayout::Nhwc => (oy * self.s * self.w + ox * self.s) * self.c,
        };
        n * self.in_sample() + pixel
    }

    /// The bases of rows `first, first + 1, ...`, stepping through samples and pixels without
    /// the three divisions per row of [`Self::row_base`] (a third of the first layer's time,
    /// whose reduction is only 75 long).
    pub fn row_bases(&self, first: usize) -> RowBases<'_> {
        let (n, p) = (first / self.positions(), first % self.positions());
        RowBases { d: self, sample: n * self.in_sample(), oy: p / self.ow, ox: p % self.ow }
    }

    /// `r`'s channel and kernel tap `(c, ky, kx)`. Reduction indices follow the input's memory
    /// order (kx then ky then c for NCHW; c then kx then ky for NHWC), so that neighbouring `r`
    /// are neighbours in memory.
    fn tap(&self, r: usize) -> (usize, usize, usize) {
        let k = self.k;
        match self.layout {
            InputLayout::Nchw => (r / (k * k), r / k % k, r % k),
            InputLayout::Nhwc => (r % self.c, r / (k * self.c), r / self.c % k),
        }
    }

    /// `x[row_base(q) + tap_offset(r)]` is the patch element `(q, r)`: the formula that
    /// [`Self::tap_offsets`] walks.
    #[cfg(test)]
    pub fn tap_offset(&self, r: usize) -> usize {
        let (c, ky, kx) = self.tap(r);
        match self.layout {
            InputLayout::Nchw => c * self.h * self.w + ky * self.w + kx,
            InputLayout::Nhwc => (ky * self.w + kx) * self.c + c,
        }
    }

    /// Where `r`'s weight sits within one output channel's (C, K, K) block.
    pub fn weight_index(&self, r: usize) -> usize {
        let (c, ky, kx) = self.tap(r);
        (c * self.k + ky) * self.k + kx
    }

    /// All tap offsets, in `r` order: [`Self::tap_offset`] of each, walked in nested loops
    /// instead of dividing per index (a loaded model's every frame builds these tables).
    pub fn tap_offsets(&self) -> Vec<u32> {
        let (c, k, h, w) = (self.c, self.k, self.h, self.w);
        let mut offsets = Vec::with_capacity(self.patch());
        // `of` checked that every offset fits in 32 bits.
        match self.layout {
            InputLayout::Nchw => {
                for ch in 0..c {
                    for ky in 0..k {
                        offsets.extend((0..k).map(|kx| (ch * h * w + ky * w + kx) as u32));
                    }
                }
            }
            InputLayout::Nhwc => {
                for ky in 0..k {
                    for kx in 0..k {
                        offsets.extend((0..c).map(|ch| ((ky * w + kx) * c + ch) as u32));
                    }
                }
            }
        }
        offsets
    }
}

/// See [`Dims::row_bases`]; endless (past the last row it goes on into samples that are not
/// there, so callers take what they need).
pub(super) struct RowBases<'a> {
    d: &'a Dims,
    sample: usize,
    oy: usize,
    ox: usize,
}

impl Iterator for RowBases<'_> {
    type Item = usize;

    fn next(&mut self) -> Option<usize> {
        let d = self.d;
        let pixel = self.oy * d.s * d.w + self.ox * d.s;
        let base = self.sample
            + match d.layout {
                InputLayout::Nchw => pixel,
                InputLayout::Nhwc => pixel * d.c,
            };
        self.ox += 1;
        if self.ox == d.ow {
            self.ox = 0;
            self.oy += 1;
            if self.oy == d.oh {
                self.oy = 0;
                self.sample += d.in_sample();
            }
        }
        Some(base)
    }
}

/// A run of output channels (or reduction indices) one kernel call covers: `start..start +
/// valid`, padded to `width` lanes (8, 12, 16 or 24).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Block {
    pub start: usize,
    pub valid: usize,
    pub width: usize,
}

/// `len` in 24-lane blocks as far as they go, the rest in one block of 16, 12 or 8 (36
/// channels: 24 + 12, where 16 + 16 + 8 needs a third more broadcasts: conv2's forward and
/// weight gradient measured 5 to 10 % faster; 12 lanes rather than 16, another 3 to 6 %).
/// Blocks differ in rows per tile, so callers tile each block on its own.
pub(super) fn mixed_blocks(start: usize, len: usize) -> Vec<Block> {
    let wide = len / 24 * 24;
    let mut out = blocks_of(start, wide, true);
    out.extend(blocks_of(start + wide, len - wide, false));
    out
}

fn blocks_of(start: usize, len: usize, wide: bool) -> Vec<Block> {
    let mut out = Vec::new();
    let mut at = 0;
    while at < len {
        let valid = (len - at).min(if wide { 24 } else { 16 });
        let width = if wide {
            24
        } else if valid <= 8 {
            8
        } else if valid <= 12 {
            12
        } else {
            16
        };
        out.push(Block { start: start + at, valid, width });
        at += valid;
    }
    out
}

/// The blocks of reduction indices for the input gradient: never across a run of indices that
/// is not contiguous in memory, so a block adds back into the input with vector stores.
/// 24-lane blocks only when 24 divides every run, so all blocks have the same rows per tile.
pub(super) fn contiguous_blocks(offsets: &[u32]) -> Vec<Block> {
    let mut runs = Vec::new();
    let mut run_start = 0;
    for r in 1..=offsets.len() {
        if r == offsets.len() || offsets[r] != offsets[r - 1] + 1 {
            runs.push((run_start, r - run_start));
            run_start = r;
        }
    }
    let wide = runs.iter().all(|(_, len)| len.is_multiple_of(24));
    runs.into_iter().flat_map(|(start, len)| blocks_of(start, len, wide)).collect()
}

/// The forward pass's weight panel for a block of output channels: `panel[r·width + l]` is
/// the weight of channel `block.start + l` at reduction index `r` (zero in padding lanes).
pub(super) fn pack_weights(weight: &[f32], d: &Dims, block: Block) -> Vec<f32> {
    let patch = d.patch();
    let mut panel = vec![0.0f32; patch * block.width];
    for r in 0..patch {
        let wi = d.weight_index(r);
        for l in 0..block.valid {
            panel[r * block.width + l] = weight[(block.start + l) * patch + wi];
        }
    }
    panel
}

/// The input gradient's panel for a block of reduction indices: `panel[o·width + l]` is the
/// weight of channel `o` at reduction index `block.start + l`.
pub(super) fn pack_transposed(weight: &[f32], d: &Dims, block: Block) -> Vec<f32> {
    let patch = d.patch();
    let mut panel = vec![0.0f32; d.o * block.width];
    for o in 0..d.o {
        for l in 0..block.valid {
            panel[o * block.width + l] = weight[o * patch + d.weight_index(block.start + l)];
        }
    }
    panel
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_address_the_same_element_in_both_layouts() {
        let nchw = Dims::of(&[2, 3, 9, 11], &[4, 3, 3, 3], 2, InputLayout::Nchw).unwrap();
        let nhwc = Dims::of(&[2, 9, 11, 3], &[4, 3, 3, 3], 2, InputLayout::Nhwc).unwrap();
        assert_eq!((nchw.oh, nchw.ow), (nhwc.oh, nhwc.ow));
        // The NHWC index of the NCHW element at `i`.
        let to_nhwc = |i: usize| {
            let (n, c, y, x) = (i / 297, i / 99 % 3, i / 11 % 9, i % 11);
            ((n * 9 + y) * 11 + x) * 3 + c
        };
        for d in [nchw, nhwc] {
            let each: Vec<u32> = (0..d.patch()).map(|r| d.tap_offset(r) as u32).collect();
            assert_eq!(d.tap_offsets(), each, "{:?}", d.layout);
        }
        let bases: Vec<usize> = nchw.row_bases(5).take(nchw.rows() - 5).collect();
        assert_eq!(bases, (5..nchw.rows()).map(|q| nchw.row_base(q)).collect::<Vec<_>>());
        for q in 0..nchw.rows() {
            for r in 0..nchw.patch() {
                let a = nchw.row_base(q) + nchw.tap_offset(r);
                // The same (c, ky, kx) in the other order of r.
                let (c, ky, kx) = nchw.tap(r);
                let r2 = (0..27).find(|&r2| nhwc.tap(r2) == (c, ky, kx)).unwrap();
                assert_eq!(to_nhwc(a), nhwc.row_base(q) + nhwc.tap_offset(r2));
                assert_eq!(nchw.weight_index(r), nhwc.weight_index(r2));
            }
        }
    }

    #[test]
    fn blocks_cover_their_range_and_split_at_gaps() {
        let b = blocks_of(0, 36, false);
        assert_eq!(
            b.iter().map(|b| (b.valid, b.width)).collect::<Vec<_>>(),
            [(16, 16), (16, 16), (4, 8)]
        );
        assert!(mixed_blocks(0, 48).iter().all(|b| b.width == 24 && b.valid == 24));
        let mixed: Vec<_> =
            mixed_blocks(0, 36).iter().map(|b| (b.start, b.valid, b.width)).collect();
        assert_eq!(mixed, [(0, 24, 24), (24, 12, 12)]);
        let wide: Vec<u32> = (0..24).chain(100..124).collect();
        assert!(contiguous_blocks(&wide).iter().all(|b| b.width == 24));
        let runs = contiguous_blocks(&[0, 1, 2, 10, 11, 20]);
        let got: Vec<_> = runs.iter().map(|b| (b.start, b.valid)).collect();
        assert_eq!(got, [(0, 3), (3, 2), (5, 1)]);
    }
}

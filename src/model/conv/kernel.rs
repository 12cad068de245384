//! The two GEMM micro-kernels every pass of the convolution is made of, each computing a tile
//! of up to [`MR`] rows by 8, 16 or 24 lanes in registers:
//!
//! - [`rows_tile`]: `tile[i][l] = init[l] + Σ_k src[rows[i] + taps[k]] · panel[k·width + l]`.
//!   Each row has its own start in `src` and the reduction walks a table of offsets, so the
//!   rows of the forward pass read the input image in place (no im2col) and the input
//!   gradient's rows read the output gradient (`taps` = `0..O`).
//! - [`cols_tile`]: `tile[i][l] += Σ_j src[bases[j] + offs[i]] · g[j·g_stride + l]`: the weight
//!   gradient, a reduction over output positions `j` of input patch elements against the output
//!   gradient's channels.
//!
//! With AVX2 and FMA (detected at run time) the tile lives in `ymm` accumulators: 6 rows of
//! two 8-lane vectors (12 accumulators, 2 weight vectors and a broadcast: 15 of the 16
//! registers), one broadcast per row and one multiply-add per vector. An 8-lane tile (6
//! multiply-adds for 8 loads) is only the tail of a row of channels; channel counts that are
//! multiples of 24 use 3 rows of three vectors instead (4 rows would need all 16 registers,
//! and LLVM then spills an accumulator: measured slower). Elsewhere the
//! same loops run portably (the compiler vectorises them for the baseline target).
//!
//! The safe entry points check every index the kernels will touch before the unchecked loops.

use std::sync::OnceLock;

/// Rows per tile, at most.
pub(super) const MR: usize = 6;

/// Lanes per row, at most.
pub(super) const LANES: usize = 24;

/// One tile of results (a `width`-lane block uses `rows_per_tile(width)` rows of `width`).
pub(super) type Tile = [[f32; LANES]; MR];

/// Rows a tile of `width` lanes has: 3 for 24 lanes (9 accumulators), else 6.
pub(super) fn rows_per_tile(width: usize) -> usize {
    if width == 24 { 3 } else { MR }
}

/// A table of offsets with its largest value, so a kernel call checks its bounds in O(1).
#[derive(Debug, Clone)]
pub(super) struct Offsets {
    values: Vec<u32>,
    max: usize,
}

impl Offsets {
    pub fn new(values: Vec<u32>) -> Self {
        let max = values.iter().copied().max().unwrap_or(0) as usize;
        Self { values, max }
    }

    pub fn as_slice(&self) -> &[u32] {
        &self.values
    }

    pub fn max(&self) -> usize {
        self.max
    }
}

pub(super) fn simd() -> bool {
    static SIMD: OnceLock<bool> = OnceLock::new();
    *SIMD.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    })
}

/// Whether the SIMD kernels run on this CPU (for benchmark reports).
pub fn simd_name() -> &'static str {
    if simd() { "avx2+fma" } else { "portable" }
}

/// See the module docs. `width` is 8, 16 or 24; rows past `rows_per_tile(width)` are unused.
pub(super) fn rows_tile(
    width: usize,
    src: &[f32],
    rows: &[usize; MR],
    taps: &Offsets,
    panel: &[f32],
    init: &[f32; LANES],
    tile: &mut Tile,
) {
    check_rows(width, src, rows, taps, panel);
    #[cfg(target_arch = "x86_64")]
    if simd() {
        // SAFETY: the features were detected above, and the asserts bound every index the
        // kernel reads: src[rows[i] + taps[k]] and panel[k·width + l] for l < width.
        #[expect(unsafe_code, reason = "calling a target_feature kernel after detection")]
        unsafe {
            avx2_rows(width, src, rows, taps, panel, init, avx2::Epilogue::Store(tile));
        }
        return;
    }
    match width {
        8 => portable_rows::<8, 6>(src, rows, taps.as_slice(), panel, init, tile),
        16 => portable_rows::<16, 6>(src, rows, taps.as_slice(), panel, init, tile),
        _ => portable_rows::<24, 3>(src, rows, taps.as_slice(), panel, init, tile),
    }
}

/// [`rows_tile`], with row `i` of the result (after ELU when `elu`) written to `dst[dst_rows[i]
/// .. dst_rows[i] + lanes]` for the first `valid` rows, straight from the registers: the
/// forward pass's output, with no tile copy and no second pass for the ELU.
#[expect(clippy::too_many_arguments, reason = "a GEMM tile's operands")]
pub(super) fn rows_tile_write(
    width: usize,
    src: &[f32],
    rows: &[usize; MR],
    taps: &Offsets,
    panel: &[f32],
    init: &[f32; LANES],
    (dst, dst_rows): (&mut [f32], &[usize; MR]),
    (valid, lanes, elu): (usize, usize, bool),
) {
    assert!(valid <= rows_per_tile(width) && lanes <= width, "{valid} rows, {lanes} lanes");
    assert!(dst_rows[..valid].iter().all(|&r| r + lanes <= dst.len()), "a row writes past dst");
    #[cfg(target_arch = "x86_64")]
    if simd() {
        check_rows(width, src, rows, taps, panel);
        // SAFETY: as in `rows_tile`, and the asserts above bound the rows written.
        #[expect(unsafe_code, reason = "calling a target_feature kernel after detection")]
        unsafe {
            let dst = dst.as_mut_ptr();
            let out = avx2::Epilogue::Write { dst, rows: dst_rows, valid, lanes, elu };
            avx2_rows(width, src, rows, taps, panel, init, out);
        }
        return;
    }
    let mut tile = [[0.0; LANES]; MR];
    rows_tile(width, src, rows, taps, panel, init, &mut tile);
    for (values, &at) in tile.iter_mut().zip(dst_rows).take(valid) {
        if elu {
            super::forward::elu_in_place(&mut values[..lanes]);
        }
        dst[at..at + lanes].copy_from_slice(&values[..lanes]);
    }
}

/// [`rows_tile`] from zero, with row `i` of the result added into `dst[dst_rows[i] ..
/// dst_rows[i] + width]` for the first `valid` rows, one after the other (rows may overlap),
/// straight from the registers: the input gradient's scatter-add.
#[expect(clippy::too_many_arguments, reason = "a GEMM tile's operands")]
pub(super) fn rows_tile_add(
    width: usize,
    src: &[f32],
    rows: &[usize; MR],
    taps: &Offsets,
    panel: &[f32],
    dst: &mut [f32],
    dst_rows: &[usize; MR],
    valid: usize,
) {
    let zero = [0.0f32; LANES];
    assert!(valid <= rows_per_tile(width), "{valid} rows in a tile of {width} lanes");
    assert!(dst_rows[..valid].iter().all(|&r| r + width <= dst.len()), "a row adds past dst");
    #[cfg(target_arch = "x86_64")]
    if simd() {
        check_rows(width, src, rows, taps, panel);
        // SAFETY: as in `rows_tile`, and the asserts above bound the rows written.
        #[expect(unsafe_code, reason = "calling a target_feature kernel after detection")]
        unsafe {
            let out = avx2::Epilogue::Add { dst: dst.as_mut_ptr(), rows: dst_rows, valid };
            avx2_rows(width, src, rows, taps, panel, &zero, out);
        }
        return;
    }
    let mut tile = [[0.0; LANES]; MR];
    rows_tile(width, src, rows, taps, panel, &zero, &mut tile);
    for (values, &at) in tile.iter().zip(dst_rows).take(valid) {
        for (acc, v) in dst[at..at + width].iter_mut().zip(values) {
            *acc += *v;
        }
    }
}

fn check_rows(width: usize, src: &[f32], rows: &[usize; MR], taps: &Offsets, panel: &[f32]) {
    let top = rows[..rows_per_tile(width)].iter().copied().max().unwrap_or(0);
    let k = taps.as_slice().len();
    assert!(matches!(width, 8 | 16 | 24), "tile width {width}");
    assert!(k == 0 || top + taps.max() < src.len(), "a row reads past its input");
    assert!(panel.len() >= k * width, "the weight panel is short");
}

/// # Safety
/// AVX2 and FMA must be available and `check_rows` must have passed for these operands.
#[cfg(target_arch = "x86_64")]
#[expect(unsafe_code, reason = "dispatching to target_feature kernels")]
unsafe fn avx2_rows(
    width: usize,
    src: &[f32],
    rows: &[usize; MR],
    taps: &Offsets,
    panel: &[f32],
    init: &[f32; LANES],
    out: avx2::Epilogue<'_>,
) {
    let (src, taps, panel) = (src.as_ptr(), taps.as_slice(), panel.as_ptr());
    // SAFETY: the caller's contract.
    unsafe {
        match width {
            8 => avx2::rows::<1, 6>(src, rows, taps, panel, init, out),
            16 => avx2::rows::<2, 6>(src, rows, taps, panel, init, out),
            _ => avx2::rows::<3, 3>(src, rows, taps, panel, init, out),
        }
    }
}

/// See the module docs. `width` is 8, 16 or 24 (rows as in [`rows_tile`]); `tile` is
/// accumulated into.
pub(super) fn cols_tile(
    width: usize,
    src: &[f32],
    bases: &Offsets,
    offs: &[usize; MR],
    g: &[f32],
    g_stride: usize,
    tile: &mut Tile,
) {
    let j = bases.as_slice().len();
    let top = offs[..rows_per_tile(width)].iter().copied().max().unwrap_or(0);
    assert!(matches!(width, 8 | 16 | 24), "tile width {width}");
    assert!(j == 0 || bases.max() + top < src.len(), "a patch element is past the input");
    assert!(j == 0 || (j - 1) * g_stride + width <= g.len(), "the gradient block is short");
    #[cfg(target_arch = "x86_64")]
    if simd() {
        // SAFETY: as in `rows_tile`: features detected, every index bounded by the asserts.
        #[expect(unsafe_code, reason = "calling a target_feature kernel after detection")]
        unsafe {
            let (src, bases, g) = (src.as_ptr(), bases.as_slice(), g.as_ptr());
            match width {
                8 => avx2::cols::<1, 6>(src, bases, offs, g, g_stride, tile),
                16 => avx2::cols::<2, 6>(src, bases, offs, g, g_stride, tile),
                _ => avx2::cols::<3, 3>(src, bases, offs, g, g_stride, tile),
            }
        }
        return;
    }
    match width {
        8 => portable_cols::<8, 6>(src, bases.as_slice(), offs, g, g_stride, tile),
        16 => portable_cols::<16, 6>(src, bases.as_slice(), offs, g, g_stride, tile),
        _ => portable_cols::<24, 3>(src, bases.as_slice(), offs, g, g_stride, tile),
    }
}

fn portable_rows<const W: usize, const R: usize>(
    src: &[f32],
    rows: &[usize; MR],
    taps: &[u32],
    panel: &[f32],
    init: &[f32; LANES],
    tile: &mut Tile,
) {
    let mut acc = [[0.0f32; W]; R];
    for row in &mut acc {
        row.copy_from_slice(&init[..W]);
    }
    for (&tap, b) in taps.iter().zip(panel.chunks_exact(W)) {
        for (row, &start) in acc.iter_mut().zip(rows) {
            let a = src[start + tap as usize];
            for (v, &b) in row.iter_mut().zip(b) {
                *v += a * b;
            }
        }
    }
    for (out, row) in tile.iter_mut().zip(&acc) {
        out[..W].copy_from_slice(row);
    }
}

fn portable_cols<const W: usize, const R: usize>(
    src: &[f32],
    bases: &[u32],
    offs: &[usize; MR],
    g: &[f32],
    g_stride: usize,
    tile: &mut Tile,
) {
    let mut acc = [[0.0f32; W]; R];
    for (row, out) in acc.iter_mut().zip(tile.iter()) {
        row.copy_from_slice(&out[..W]);
    }
    for (j, &base) in bases.iter().enumerate() {
        let b = &g[j * g_stride..j * g_stride + W];
        for (row, &off) in acc.iter_mut().zip(offs) {
            let a = src[base as usize + off];
            for (v, &b) in row.iter_mut().zip(b) {
                *v += a * b;
            }
        }
    }
    for (out, row) in tile.iter_mut().zip(&acc) {
        out[..W].copy_from_slice(row);
    }
}

#[cfg(target_arch = "x86_64")]
#[expect(unsafe_code, reason = "AVX2 intrinsics on raw pointers, bounds checked by the callers")]
mod avx2 {
    use std::arch::x86_64::{
        __m256, _CMP_LT_OQ, _mm256_add_epi32, _mm256_add_ps, _mm256_andnot_ps, _mm256_blendv_ps,
        _mm256_broadcast_ss, _mm256_castps_si256, _mm256_castsi256_ps, _mm256_cmp_ps,
        _mm256_fmadd_ps, _mm256_loadu_ps, _mm256_max_ps, _mm256_min_ps, _mm256_mul_ps,
        _mm256_set1_epi32, _mm256_set1_ps, _mm256_setzero_ps, _mm256_slli_epi32, _mm256_storeu_ps,
        _mm256_sub_epi32, _mm256_sub_ps,
    };

    use super::{MR, Tile};

    /// Where a rows kernel's result goes.
    pub(in super::super) enum Epilogue<'a> {
        /// Into a tile.
        Store(&'a mut Tile),
        /// Added into `dst` at `rows[i]` for the first `valid` rows, in order.
        Add { dst: *mut f32, rows: &'a [usize; MR], valid: usize },
        /// The first `lanes` lanes written to `dst` at `rows[i]` for the first `valid` rows,
        /// after ELU when `elu`.
        Write { dst: *mut f32, rows: &'a [usize; MR], valid: usize, lanes: usize, elu: bool },
    }

    /// `elu(z)` on 8 lanes: the same operations, in the same order, as
    /// `forward::elu::<true>` (so both give the same bits).
    #[target_feature(enable = "avx2,fma")]
    fn elu8(z: __m256) -> __m256 {
        const LN2_HI: f32 = 0.693_145_75;
        const LN2_LO: f32 = 1.428_606_8e-6;
        const SHIFT: f32 = 12_582_912.0;
        let zero = _mm256_setzero_ps();
        let neg = _mm256_min_ps(z, zero);
        let shifted = _mm256_fmadd_ps(
            _mm256_max_ps(neg, _mm256_set1_ps(-87.0)),
            _mm256_set1_ps(std::f32::consts::LOG2_E),
            _mm256_set1_ps(SHIFT),
        );
        let i = _mm256_sub_ps(shifted, _mm256_set1_ps(SHIFT));
        let minus_i = _mm256_sub_ps(zero, i);
        let r = _mm256_fmadd_ps(
            minus_i,
            _mm256_set1_ps(LN2_LO),
            _mm256_fmadd_ps(minus_i, _mm256_set1_ps(LN2_HI), neg),
        );
        let mut p = _mm256_set1_ps(1.0 / 720.0);
        for c in [1.0 / 120.0, 1.0 / 24.0, 1.0 / 6.0, 1.0 / 2.0, 1.0, 1.0] {
            p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(c));
        }
        let bits = _mm256_sub_epi32(
            _mm256_castps_si256(shifted),
            _mm256_castps_si256(_mm256_set1_ps(SHIFT)),
        );
        let scale = _mm256_castsi256_ps(_mm256_slli_epi32(
            _mm256_add_epi32(bits, _mm256_set1_epi32(127)),
            23,
        ));
        // Below -87 the scalar version's exp is 0: the same -1 after the subtraction.
        let tiny = _mm256_cmp_ps(neg, _mm256_set1_ps(-87.0), _CMP_LT_OQ);
        let e = _mm256_andnot_ps(tiny, _mm256_mul_ps(p, scale));
        let e = _mm256_sub_ps(e, _mm256_set1_ps(1.0));
        _mm256_blendv_ps(z, e, _mm256_cmp_ps(z, zero, _CMP_LT_OQ))
    }

    /// `R` rows of `V` vectors of 8 lanes.
    ///
    /// # Safety
    /// AVX2 and FMA must be available; `src[rows[i] + taps[k]]` and `panel[k·8V .. k·8V + 8V]`
    /// must be in bounds for every `i < R` and `k`, and with `Epilogue::Add`, `dst[rows[i] ..
    /// rows[i] + 8V]` for every `i < valid` (`.. rows[i] + lanes]` with `Epilogue::Write`).
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn rows<const V: usize, const R: usize>(
        src: *const f32,
        rows: &[usize; MR],
        taps: &[u32],
        panel: *const f32,
        init: &[f32; super::LANES],
        out: Epilogue<'_>,
    ) {
        // SAFETY (whole body): the caller's contract above.
        unsafe {
            let init: [__m256; V] =
                std::array::from_fn(|v| _mm256_loadu_ps(init.as_ptr().add(8 * v)));
            let mut acc = [init; R];
            let starts: [*const f32; R] = std::array::from_fn(|i| src.add(rows[i]));
            for (k, &tap) in taps.iter().enumerate() {
                let bk = panel.add(k * 8 * V);
                let b: [__m256; V] = std::array::from_fn(|v| _mm256_loadu_ps(bk.add(8 * v)));
                for i in 0..R {
                    let a = _mm256_broadcast_ss(&*starts[i].add(tap as usize));
                    for v in 0..V {
                        acc[i][v] = _mm256_fmadd_ps(a, b[v], acc[i][v]);
                    }
                }
            }
            match out {
                Epilogue::Store(tile) => {
                    for (row, acc) in tile.iter_mut().zip(&acc) {
                        for (v, acc) in acc.iter().enumerate() {
                            _mm256_storeu_ps(row.as_mut_ptr().add(8 * v), *acc);
                        }
                    }
                }
                Epilogue::Write { dst, rows, valid, lanes, elu } => {
                    for (i, acc) in acc.iter().enumerate().take(valid.min(R)) {
                        let at = dst.add(rows[i]);
                        for (v, acc) in acc.iter().enumerate() {
                            let value = if elu { elu8(*acc) } else { *acc };
                            if 8 * (v + 1) <= lanes {
                                _mm256_storeu_ps(at.add(8 * v), value);
                            } else if 8 * v < lanes {
                                let mut part = [0.0f32; 8];
                                _mm256_storeu_ps(part.as_mut_ptr(), value);
                                let n = lanes - 8 * v;
                                std::ptr::copy_nonoverlapping(part.as_ptr(), at.add(8 * v), n);
                            }
                        }
                    }
                }
                Epilogue::Add { dst, rows, valid } => {
                    // Row by row, loads after the previous row's stores: patches overlap.
                    for (i, acc) in acc.iter().enumerate().take(valid.min(R)) {
                        let at = dst.add(rows[i]);
                        for (v, acc) in acc.iter().enumerate() {
                            let p = at.add(8 * v);
                            _mm256_storeu_ps(p, _mm256_add_ps(_mm256_loadu_ps(p), *acc));
                        }
                    }
                }
            }
        }
    }

    /// `R` rows of `V` vectors of 8 lanes, accumulating into `tile`.
    ///
    /// # Safety
    /// AVX2 and FMA must be available; `src[bases[j] + offs[i]]` and `g[j·g_stride ..
    /// j·g_stride + 8V]` must be in bounds for every `i < R` and `j`.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn cols<const V: usize, const R: usize>(
        src: *const f32,
        bases: &[u32],
        offs: &[usize; MR],
        g: *const f32,
        g_stride: usize,
        tile: &mut Tile,
    ) {
        // SAFETY (whole body): the caller's contract above.
        unsafe {
            let mut acc: [[__m256; V]; R] = std::array::from_fn(|i| {
                std::array::from_fn(|v| _mm256_loadu_ps(tile[i].as_ptr().add(8 * v)))
            });
            for (j, &base) in bases.iter().enumerate() {
                let start = src.add(base as usize);
                let gj = g.add(j * g_stride);
                let b: [__m256; V] = std::array::from_fn(|v| _mm256_loadu_ps(gj.add(8 * v)));
                for i in 0..R {
                    let a = _mm256_broadcast_ss(&*start.add(offs[i]));
                    for v in 0..V {
                        acc[i][v] = _mm256_fmadd_ps(a, b[v], acc[i][v]);
                    }
                }
            }
            for (row, acc) in tile.iter_mut().zip(&acc) {
                for (v, acc) in acc.iter().enumerate() {
                    _mm256_storeu_ps(row.as_mut_ptr().add(8 * v), *acc);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The SIMD kernels (when this CPU has them) against the portable ones, which are plain
    /// loops over the formulas in the module docs, for every tile shape.
    #[test]
    fn simd_and_portable_kernels_agree() {
        let src: Vec<f32> = (0..500).map(|i| ((i * 37 % 101) as f32 - 50.0) / 50.0).collect();
        let taps = Offsets::new(vec![0, 1, 2, 7, 40, 41, 99]);
        let panel: Vec<f32> = (0..7 * 24).map(|i| ((i * 13 % 29) as f32 - 14.0) / 14.0).collect();
        let rows = [0, 3, 10, 200, 201, 390];
        let init: [f32; LANES] = std::array::from_fn(|l| l as f32 * 0.1);
        let bases = Offsets::new(vec![0, 5, 17, 300]);
        let offs = [0, 1, 2, 3, 50, 99];
        for width in [8, 16, 24] {
            let (mut fast, mut plain) = ([[0.0; LANES]; MR], [[0.0; LANES]; MR]);
            rows_tile(width, &src, &rows, &taps, &panel, &init, &mut fast);
            let t = taps.as_slice();
            match width {
                8 => portable_rows::<8, 6>(&src, &rows, t, &panel, &init, &mut plain),
                16 => portable_rows::<16, 6>(&src, &rows, t, &panel, &init, &mut plain),
                _ => portable_rows::<24, 3>(&src, &rows, t, &panel, &init, &mut plain),
            }
            assert_close(&fast, &plain, width);
            // One element by the formula.
            let want = init[2]
                + t.iter()
                    .enumerate()
                    .map(|(k, &tap)| src[rows[2] + tap as usize] * panel[k * width + 2])
                    .sum::<f32>();
            assert!((fast[2][2] - want).abs() < 1e-5, "{} against {want}", fast[2][2]);

            let (mut fast, mut plain) = ([[1.0; LANES]; MR], [[1.0; LANES]; MR]);
            cols_tile(width, &src, &bases, &offs, &panel, 30, &mut fast);
            let b = bases.as_slice();
            match width {
                8 => portable_cols::<8, 6>(&src, b, &offs, &panel, 30, &mut plain),
                16 => portable_cols::<16, 6>(&src, b, &offs, &panel, 30, &mut plain),
                _ => portable_cols::<24, 3>(&src, b, &offs, &panel, 30, &mut plain),
            }
            assert_close(&fast, &plain, width);
            let want = 1.0
                + b.iter()
                    .enumerate()
                    .map(|(j, &base)| src[base as usize + offs[1]] * panel[j * 30 + 5])
                    .sum::<f32>();
            assert!((fast[1][5] - want).abs() < 1e-5, "{} against {want}", fast[1][5]);
        }
    }

    /// The fused scatter-add against the tile plus a plain add, with rows that overlap (each
    /// row must see the previous row's sum).
    #[test]
    fn adding_a_tile_into_overlapping_rows_matches_adding_it_row_by_row() {
        let src: Vec<f32> = (0..300).map(|i| ((i * 7 % 23) as f32 - 11.0) / 11.0).collect();
        let taps = Offsets::new((0..5).collect());
        let panel: Vec<f32> = (0..5 * 24).map(|i| ((i * 5 % 17) as f32 - 8.0) / 8.0).collect();
        let rows = [0, 5, 10, 15, 20, 25];
        for width in [8, 16, 24] {
            let valid = rows_per_tile(width) - 1;
            let dst_rows = [0, 4, 8, 12, 16, 20];
            let mut want: Vec<f32> = (0..64).map(|i| i as f32).collect();
            let mut got = want.clone();
            let mut tile = [[0.0; LANES]; MR];
            rows_tile(width, &src, &rows, &taps, &panel, &[0.0; LANES], &mut tile);
            for (values, &at) in tile.iter().zip(&dst_rows).take(valid) {
                for (acc, v) in want[at..at + width].iter_mut().zip(values) {
                    *acc += *v;
                }
            }
            rows_tile_add(width, &src, &rows, &taps, &panel, &mut got, &dst_rows, valid);
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).abs() < 1e-5, "width {width}: {got:?} against {want:?}");
            }
        }
    }

    /// The write epilogue (ELU in registers, partial lane counts) against the tile, the scalar
    /// ELU and a copy.
    #[test]
    fn writing_a_tile_with_elu_matches_the_tile_and_the_scalar_elu() {
        let src: Vec<f32> = (0..300).map(|i| ((i * 7 % 23) as f32 - 11.0) / 3.0).collect();
        let taps = Offsets::new((0..9).collect());
        let panel: Vec<f32> = (0..9 * 24).map(|i| ((i * 5 % 17) as f32 - 8.0) / 4.0).collect();
        let rows = [0, 5, 10, 15, 20, 25];
        let init: [f32; LANES] = std::array::from_fn(|l| l as f32 * 0.3 - 3.0);
        for (width, lanes) in [(8, 4), (16, 16), (16, 12), (24, 24)] {
            let valid = rows_per_tile(width);
            let dst_rows = std::array::from_fn(|i| i * 30);
            let mut got = vec![7.0f32; 200];
            let args = (valid, lanes, true);
            rows_tile_write(width, &src, &rows, &taps, &panel, &init, (&mut got, &dst_rows), args);
            let mut tile = [[0.0; LANES]; MR];
            rows_tile(width, &src, &rows, &taps, &panel, &init, &mut tile);
            let mut want = vec![7.0f32; 200];
            for (values, &at) in tile.iter_mut().zip(&dst_rows).take(valid) {
                super::super::forward::elu_in_place(&mut values[..lanes]);
                want[at..at + lanes].copy_from_slice(&values[..lanes]);
            }
            assert!(want.iter().any(|v| *v < 0.0 && *v > -1.0), "some ELU values are curved");
            for (g, w) in got.iter().zip(&want) {
                assert!(
                    (g - w).abs() <= 1e-6 * w.abs().max(1.0),
                    "{width}/{lanes}: {g} against {w}"
                );
            }
        }
    }

    fn assert_close(a: &Tile, b: &Tile, width: usize) {
        for (ra, rb) in a.iter().zip(b).take(rows_per_tile(width)) {
            for (x, y) in ra[..width].iter().zip(&rb[..width]) {
                assert!((x - y).abs() < 1e-5, "{x} against {y}");
            }
        }
    }

    #[test]
    #[should_panic(expected = "past its input")]
    fn a_row_past_the_input_is_refused() {
        let src = [0.0f32; 10];
        let taps = Offsets::new(vec![0, 5]);
        let mut tile = [[0.0; LANES]; MR];
        rows_tile(8, &src, &[0, 0, 0, 0, 0, 5], &taps, &[0.0; 16], &[0.0; LANES], &mut tile);
    }
}

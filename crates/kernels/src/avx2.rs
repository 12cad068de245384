//! The AVX2 and FMA versions of the micro-kernels (see the crate docs), compiled with
//! those features enabled and called only after they were detected at run time.
#![expect(unsafe_code, reason = "AVX2 intrinsics on raw pointers, bounds checked by the callers")]

use std::arch::x86_64::{
    __m128, __m256, _mm_add_ps, _mm_broadcast_ss, _mm_fmadd_ps, _mm_loadu_ps, _mm_setzero_ps,
    _mm_storeu_ps, _mm256_add_ps, _mm256_blendv_ps, _mm256_broadcast_ss, _mm256_castps_si256,
    _mm256_castps256_ps128, _mm256_castsi256_ps, _mm256_extractf128_ps, _mm256_fmadd_ps,
    _mm256_fmsub_ps, _mm256_fnmadd_ps, _mm256_loadu_ps, _mm256_max_ps, _mm256_min_ps,
    _mm256_set_m128, _mm256_set1_epi32, _mm256_set1_ps, _mm256_setzero_ps, _mm256_slli_epi32,
    _mm256_storeu_ps, _mm256_sub_epi32, _mm256_sub_ps,
};

use super::{ColsTile, MR, Tile};

/// Where a rows kernel's result goes.
pub(super) enum Epilogue<'a> {
    /// Into a tile.
    Store(&'a mut Tile),
    /// Added into `dst` at `rows[i]` for the first `valid` rows, in order.
    Add { dst: *mut f32, rows: &'a [usize; MR], valid: usize },
    /// The first `lanes` lanes written to `dst` at `rows[i]` for the first `valid` rows,
    /// after ELU when `elu`.
    Write { dst: *mut f32, rows: &'a [usize; MR], valid: usize, lanes: usize, elu: bool },
}

/// `elu(z)` on `N` vectors of 8 lanes: [`crate::elu_in_place`]'s steps, with fused
/// multiply-adds (tested against libm in the crate's tests). Each step runs on all `N` vectors
/// before the next, so the `N` dependency chains (about 15 operations each) overlap: one
/// vector at a time, the forward pass's epilogue was 30 % of the first layer's kernel time.
#[target_feature(enable = "avx2,fma")]
fn elu<const N: usize>(z: [__m256; N]) -> [__m256; N] {
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    const SHIFT: f32 = 12_582_912.0;
    let zero = _mm256_setzero_ps();
    // Clamped at -87, exp is about 1.6e-38 (a normal float) and `exp - 1` rounds to exactly
    // -1, as the scalar version's explicit 0 does: no mask needed below -87.
    let mut neg = [zero; N];
    let mut shifted = [zero; N];
    let mut r = [zero; N];
    for j in 0..N {
        neg[j] = _mm256_max_ps(_mm256_min_ps(z[j], zero), _mm256_set1_ps(-87.0));
    }
    for j in 0..N {
        let log2e = _mm256_set1_ps(std::f32::consts::LOG2_E);
        shifted[j] = _mm256_fmadd_ps(neg[j], log2e, _mm256_set1_ps(SHIFT));
    }
    for j in 0..N {
        let i = _mm256_sub_ps(shifted[j], _mm256_set1_ps(SHIFT));
        let hi = _mm256_fnmadd_ps(i, _mm256_set1_ps(LN2_HI), neg[j]);
        r[j] = _mm256_fnmadd_ps(i, _mm256_set1_ps(LN2_LO), hi);
    }
    let mut p = [_mm256_set1_ps(1.0 / 720.0); N];
    for c in [1.0 / 120.0, 1.0 / 24.0, 1.0 / 6.0, 1.0 / 2.0, 1.0, 1.0] {
        for j in 0..N {
            p[j] = _mm256_fmadd_ps(p[j], r[j], _mm256_set1_ps(c));
        }
    }
    let mut out = [zero; N];
    for j in 0..N {
        // 2^i: the low bits of `shifted` hold i; i + 127 in the exponent field.
        let bias = _mm256_set1_epi32(SHIFT.to_bits() as i32 - 127);
        let bits = _mm256_sub_epi32(_mm256_castps_si256(shifted[j]), bias);
        let scale = _mm256_castsi256_ps(_mm256_slli_epi32(bits, 23));
        let e = _mm256_fmsub_ps(p[j], scale, _mm256_set1_ps(1.0));
        // The sign bit picks: `e` below zero, `z` itself from +0 up (at -0, `e` is 0).
        out[j] = _mm256_blendv_ps(z[j], e, z[j]);
    }
    out
}

/// The ELU of `R` half vectors (4 lanes each), two to a full vector.
#[target_feature(enable = "avx2,fma")]
#[expect(clippy::needless_range_loop, reason = "`h` indexes the inner arrays of two rows")]
fn elu_halves<const H: usize, const R: usize>(acc: &mut [[__m128; H]; R]) {
    for h in 0..H {
        for i in (0..R).step_by(2) {
            let upper = if i + 1 < R { acc[i + 1][h] } else { _mm_setzero_ps() };
            let [both] = elu([_mm256_set_m128(upper, acc[i][h])]);
            acc[i][h] = _mm256_castps256_ps128(both);
            if i + 1 < R {
                acc[i + 1][h] = _mm256_extractf128_ps::<1>(both);
            }
        }
    }
}

/// `R` rows of `V` vectors of 8 lanes and `H` (0 or 1) of 4: `8V + 4H` lanes. The 4-lane
/// half is a 128-bit multiply-add, which Zen 1 runs in half the time of a 256-bit one: 36
/// channels are 24 + 12 lanes, where 24 + 16 spent a tenth of the work on padding.
///
/// # Safety
/// AVX2 and FMA must be available; `src[rows[i] + taps[k]]` and `panel[k·w .. k·w + w]` (`w =
/// 8V + 4H`) must be in bounds for every `i < R` and `k`, and with `Epilogue::Add`,
/// `dst[rows[i] .. rows[i] + w]` for every `i < valid` (`.. rows[i] + lanes]` with
/// `Epilogue::Write`).
#[target_feature(enable = "avx2,fma")]
#[inline]
pub(super) unsafe fn rows<const V: usize, const H: usize, const R: usize>(
    src: *const f32,
    rows: &[usize; MR],
    taps: &[u32],
    panel: *const f32,
    init: &[f32; super::LANES],
    out: Epilogue<'_>,
) {
    let width = 8 * V + 4 * H;
    // SAFETY (whole body): the caller's contract above.
    unsafe {
        let init_v: [__m256; V] =
            std::array::from_fn(|v| _mm256_loadu_ps(init.as_ptr().add(8 * v)));
        let init_h: [__m128; H] = std::array::from_fn(|_| _mm_loadu_ps(init.as_ptr().add(8 * V)));
        let (mut acc, mut acc_h) = ([init_v; R], [init_h; R]);
        let starts: [*const f32; R] = std::array::from_fn(|i| src.add(rows[i]));
        for (k, &tap) in taps.iter().enumerate() {
            let bk = panel.add(k * width);
            let b: [__m256; V] = std::array::from_fn(|v| _mm256_loadu_ps(bk.add(8 * v)));
            let b_h: [__m128; H] = std::array::from_fn(|_| _mm_loadu_ps(bk.add(8 * V)));
            for i in 0..R {
                let at = &*starts[i].add(tap as usize);
                let a = _mm256_broadcast_ss(at);
                for v in 0..V {
                    acc[i][v] = _mm256_fmadd_ps(a, b[v], acc[i][v]);
                }
                // A broadcast of its own: the low half of `a` measured 9 % slower.
                for h in 0..H {
                    acc_h[i][h] = _mm_fmadd_ps(_mm_broadcast_ss(at), b_h[h], acc_h[i][h]);
                }
            }
        }
        // Row i's lanes, stored from the registers at `at`.
        let store = |at: *mut f32, acc: &[__m256; V], acc_h: &[__m128; H]| {
            for (v, acc) in acc.iter().enumerate() {
                _mm256_storeu_ps(at.add(8 * v), *acc);
            }
            for acc in acc_h {
                _mm_storeu_ps(at.add(8 * V), *acc);
            }
        };
        match out {
            Epilogue::Store(tile) => {
                for (i, row) in tile.iter_mut().enumerate().take(R) {
                    store(row.as_mut_ptr(), &acc[i], &acc_h[i]);
                }
            }
            Epilogue::Write { dst, rows, valid, lanes, elu: with_elu } => {
                if with_elu {
                    for row in &mut acc {
                        *row = elu(*row);
                    }
                    elu_halves(&mut acc_h);
                }
                if valid >= R && lanes == width {
                    // Every row and lane: unrolled, straight from the registers.
                    for i in 0..R {
                        store(dst.add(rows[i]), &acc[i], &acc_h[i]);
                    }
                    return;
                }
                for i in 0..valid.min(R) {
                    let mut part = [0.0f32; super::LANES];
                    store(part.as_mut_ptr(), &acc[i], &acc_h[i]);
                    let n = lanes.min(width);
                    std::ptr::copy_nonoverlapping(part.as_ptr(), dst.add(rows[i]), n);
                }
            }
            Epilogue::Add { dst, rows, valid } => {
                // Row by row, loads after the previous row's stores: patches overlap.
                for i in 0..valid.min(R) {
                    let at = dst.add(rows[i]);
                    for (v, acc) in acc[i].iter().enumerate() {
                        let p = at.add(8 * v);
                        _mm256_storeu_ps(p, _mm256_add_ps(_mm256_loadu_ps(p), *acc));
                    }
                    for acc in &acc_h[i] {
                        let p = at.add(8 * V);
                        _mm_storeu_ps(p, _mm_add_ps(_mm_loadu_ps(p), *acc));
                    }
                }
            }
        }
    }
}

/// [`rows`] over `src_rows` `R` at a time, row `i`'s first `lanes` lanes written at
/// `dst_rows[i]` (after ELU when `elu`); the rows past the last whole tile one at a time
/// (a dense layer's single frame is one row: a tile would compute it `R` times over).
///
/// # Safety
/// As [`rows`] with `Epilogue::Write`, for every row of the two lists (of equal length).
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn rows_write<const V: usize, const H: usize, const R: usize>(
    src: *const f32,
    (src_rows, dst_rows): (&[usize], &[usize]),
    taps: &[u32],
    panel: *const f32,
    init: &[f32; super::LANES],
    (dst, lanes, elu): (*mut f32, usize, bool),
) {
    let whole = src_rows.len() / R * R;
    for (src_tile, dst_tile) in src_rows[..whole].chunks(R).zip(dst_rows[..whole].chunks(R)) {
        let tile_rows: [usize; MR] = std::array::from_fn(|i| src_tile[i % R]);
        let tile_dst: [usize; MR] = std::array::from_fn(|i| dst_tile[i % R]);
        let out = Epilogue::Write { dst, rows: &tile_dst, valid: R, lanes, elu };
        // SAFETY: the caller's contract, tile by tile (rows past `R` are not read).
        unsafe { rows::<V, H, R>(src, &tile_rows, taps, panel, init, out) };
    }
    for (&row, &at) in src_rows[whole..].iter().zip(&dst_rows[whole..]) {
        let out = Epilogue::Write { dst, rows: &[at; MR], valid: 1, lanes, elu };
        // SAFETY: the caller's contract, for one of its rows.
        unsafe { rows::<V, H, 1>(src, &[row; MR], taps, panel, init, out) };
    }
}

/// `R` rows of `V` vectors of 8 lanes and `H` of 4 (as in [`rows`]), accumulating into
/// `sum[sum_rows[i] .. sum_rows[i] + 8V + 4H]`.
///
/// # Safety
/// AVX2 and FMA must be available; `src[bases[j] + offs[i]]` and `g[j·g_stride ..
/// j·g_stride + 8V + 4H]` must be in bounds for every `i < R` and `j`, and `sum` must point
/// into a live buffer, borrowed exclusively, that holds every row it names.
#[target_feature(enable = "avx2,fma")]
#[inline]
pub(super) unsafe fn cols<const V: usize, const H: usize, const R: usize>(
    src: *const f32,
    bases: &[u32],
    offs: &[usize; MR],
    (g, g_stride): (*const f32, usize),
    (sum, sum_rows): (*mut f32, &[usize; MR]),
) {
    // SAFETY (whole body): the caller's contract above.
    unsafe {
        let row = |i: usize| sum.add(sum_rows[i]);
        let mut acc: [[__m256; V]; R] =
            std::array::from_fn(|i| std::array::from_fn(|v| _mm256_loadu_ps(row(i).add(8 * v))));
        let mut acc_h: [[__m128; H]; R] =
            std::array::from_fn(|i| std::array::from_fn(|_| _mm_loadu_ps(row(i).add(8 * V))));
        for (j, &base) in bases.iter().enumerate() {
            let start = src.add(base as usize);
            let gj = g.add(j * g_stride);
            let b: [__m256; V] = std::array::from_fn(|v| _mm256_loadu_ps(gj.add(8 * v)));
            let b_h: [__m128; H] = std::array::from_fn(|_| _mm_loadu_ps(gj.add(8 * V)));
            for i in 0..R {
                let at = &*start.add(offs[i]);
                let a = _mm256_broadcast_ss(at);
                for v in 0..V {
                    acc[i][v] = _mm256_fmadd_ps(a, b[v], acc[i][v]);
                }
                for h in 0..H {
                    acc_h[i][h] = _mm_fmadd_ps(_mm_broadcast_ss(at), b_h[h], acc_h[i][h]);
                }
            }
        }
        for i in 0..R {
            for (v, acc) in acc[i].iter().enumerate() {
                _mm256_storeu_ps(row(i).add(8 * v), *acc);
            }
            for acc in &acc_h[i] {
                _mm_storeu_ps(row(i).add(8 * V), *acc);
            }
        }
    }
}

/// [`cols`] for each tile of `tiles` in turn, over the same positions (`bases`) and gradient
/// rows `g`: one call for a block's tiles, so a block of few positions costs no more than its
/// multiply-adds.
///
/// # Safety
/// As [`cols`], for every tile.
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn cols_each<const V: usize, const H: usize, const R: usize>(
    src: *const f32,
    bases: &[u32],
    tiles: &[ColsTile],
    g: (*const f32, usize),
    sum: *mut f32,
) {
    for tile in tiles {
        // SAFETY: the caller's contract, tile by tile.
        unsafe { cols::<V, H, R>(src, bases, &tile.offs, g, (sum, &tile.rows)) };
    }
}

/// [`elu`] on one vector's worth of values, for the accuracy test.
#[cfg(test)]
#[target_feature(enable = "avx2,fma")]
pub(super) fn elu_lanes(values: [f32; 8]) -> [f32; 8] {
    let mut out = [0.0f32; 8];
    // SAFETY: both arrays hold 8 floats.
    unsafe { _mm256_storeu_ps(out.as_mut_ptr(), elu([_mm256_loadu_ps(values.as_ptr())])[0]) };
    out
}

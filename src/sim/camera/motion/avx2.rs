//! The motion pass's rows eight pixels at a time, with AVX2 (detected at run time).
//!
//! One pixel at a time, a sample's bilinear read is a chain of dependent steps (clamp, index,
//! four loads, three interpolations) that leaves most of the core idle. Here each step runs on
//! eight neighbouring pixels at once, their texels fetched by gathers. Every lane does the
//! scalar pass's IEEE operations in its order (no fused multiply-add; `i / n` and `1 / n` by
//! division, as the scalar table and scale are made), so the bytes are the scalar pass's: the
//! parent module's tests hold both to a plainly written pass.
//!
//! Pixels whose smears have fewer samples than their neighbours' sit out the later steps (their
//! sums are kept by a blend), and the lanes of pixels the pass leaves alone (the hood, and a
//! still frame's sharp pixels) are never written.
#![expect(unsafe_code, reason = "AVX2 intrinsics and gathers at indices clamped into the frame")]

use std::arch::x86_64::{
    __m128, __m256, __m256i, _CMP_GT_OQ, _CMP_LE_OQ, _CMP_LT_OQ, _MM_FROUND_NO_EXC,
    _MM_FROUND_TO_NEAREST_INT, _mm_setzero_si128, _mm256_add_epi32, _mm256_add_pd, _mm256_add_ps,
    _mm256_and_pd, _mm256_and_ps, _mm256_and_si256, _mm256_andnot_ps, _mm256_blendv_ps,
    _mm256_castps_si256, _mm256_castps256_ps128, _mm256_castsi256_pd, _mm256_castsi256_ps,
    _mm256_ceil_pd, _mm256_cmp_pd, _mm256_cmp_ps, _mm256_cmpeq_epi32, _mm256_cmpgt_epi32,
    _mm256_cvtepi32_ps, _mm256_cvtpd_epi32, _mm256_cvtps_pd, _mm256_cvtsi256_si32,
    _mm256_cvttps_epi32, _mm256_div_ps, _mm256_extractf128_ps, _mm256_i32gather_ps,
    _mm256_loadu_ps, _mm256_loadu_si256, _mm256_max_epi32, _mm256_max_pd, _mm256_max_ps,
    _mm256_min_epi32, _mm256_min_epu32, _mm256_min_pd, _mm256_min_ps, _mm256_movemask_pd,
    _mm256_movemask_ps, _mm256_mul_pd, _mm256_mul_ps, _mm256_mullo_epi32,
    _mm256_permute2x128_si256, _mm256_permutevar8x32_ps, _mm256_round_pd, _mm256_set_m128,
    _mm256_set_m128i, _mm256_set1_epi32, _mm256_set1_epi64x, _mm256_set1_pd, _mm256_set1_ps,
    _mm256_setr_epi32, _mm256_setzero_ps, _mm256_shuffle_epi32, _mm256_sqrt_pd, _mm256_storeu_ps,
    _mm256_storeu_si256, _mm256_sub_pd, _mm256_sub_ps,
};

use super::{HAIR, MAX_SAMPLES, Motion, Texel, sample_count};
use crate::sim::camera::{HEIGHT, WIDTH};

/// Pixels a step works on.
const LANES: usize = 8;
const _: () = assert!(WIDTH.is_multiple_of(LANES), "a row is whole groups of eight pixels");

/// Row `v` of the moved frame, as [`Motion::row_portable`] makes it, when this CPU has AVX2;
/// `false` (and nothing written) when it has not.
pub(super) fn row(m: &Motion, src: &[Texel; WIDTH * HEIGHT], v: usize, out: &mut [u8]) -> bool {
    if !std::arch::is_x86_feature_detected!("avx2") {
        return false;
    }
    assert_eq!(out.len(), WIDTH * 3, "a row is WIDTH RGB pixels");
    // SAFETY: AVX2 was detected just above.
    unsafe { row_avx2(m, src, v, out) };
    true
}

/// Eight lanes of `f32` from `values[at..at + 8]`.
#[target_feature(enable = "avx2")]
fn load(values: &[f32], at: usize) -> __m256 {
    let lanes = &values[at..at + LANES];
    // SAFETY: `lanes` holds the eight floats read.
    unsafe { _mm256_loadu_ps(lanes.as_ptr()) }
}

/// `table[index]` per lane, for indices already clamped below `table.len()`.
///
/// # Safety
/// Every lane of `index`, read as unsigned, must be below `table.len()`.
#[target_feature(enable = "avx2")]
unsafe fn gather(table: *const f32, index: __m256i) -> __m256 {
    // SAFETY: the caller's contract.
    unsafe { _mm256_i32gather_ps::<4>(table, index) }
}

/// `min(trunc(x), top)` per lane, as `lanes::truncate(x).min(top)`: a value that does not fit
/// (NaN, negative, huge) truncates to a pattern that is above `top` unsigned, so it gives `top`.
#[target_feature(enable = "avx2")]
fn index_below(x: __m256, top: usize) -> __m256i {
    _mm256_min_epu32(_mm256_cvttps_epi32(x), _mm256_set1_epi32(top as i32))
}

#[target_feature(enable = "avx2")]
fn row_avx2(m: &Motion, src: &[Texel; WIDTH * HEIGHT], v: usize, out: &mut [u8]) {
    let splat = _mm256_set1_ps;
    let (cx, cy) = (WIDTH as f32 / 2.0, HEIGHT as f32 / 2.0);
    let y = v as f32 + 0.5 - cy;
    let (y_sin, y_cos) = (y * m.sin, y * m.cos);
    let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    for u0 in (0..WIDTH).step_by(LANES) {
        // The hood, its edge included, rolls with the camera: it stays where it is.
        let mut moved = _mm256_cmp_ps::<_CMP_LE_OQ>(splat(v as f32 + 1.0), load(&m.hood, u0));
        if _mm256_movemask_ps(moved) == 0 {
            continue;
        }
        let (sx, sy) = if m.rolled {
            let (x_cos, x_sin) = (load(&m.turned[0], u0), load(&m.turned[1], u0));
            (
                _mm256_add_ps(_mm256_sub_ps(x_cos, splat(y_sin)), splat(cx)),
                _mm256_add_ps(_mm256_add_ps(x_sin, splat(y_cos)), splat(cy)),
            )
        } else {
            let u = _mm256_cvtepi32_ps(_mm256_add_epi32(_mm256_set1_epi32(u0 as i32), lane));
            (_mm256_add_ps(u, splat(0.5)), splat(v as f32 + 0.5))
        };
        let share = if m.blurred {
            let row = index_below(_mm256_max_ps(sy, _mm256_setzero_ps()), HEIGHT - 1);
            // SAFETY: `row` is at most HEIGHT - 1, and `flow` holds HEIGHT values.
            unsafe { gather(m.flow.as_ptr(), row) }
        } else {
            _mm256_setzero_ps()
        };
        let dx = _mm256_mul_ps(_mm256_sub_ps(sx, splat(m.focus[0])), share);
        let dy = _mm256_mul_ps(_mm256_sub_ps(sy, splat(m.focus[1])), share);
        let counts = sample_counts(dx, dy);
        if !m.rolled {
            // A sharp pixel of an unrolled frame is left as it is.
            let single = _mm256_castsi256_ps(_mm256_cmpeq_epi32(counts, _mm256_set1_epi32(1)));
            moved = _mm256_andnot_ps(single, moved);
        }
        let moved_bits = _mm256_movemask_ps(moved);
        if moved_bits == 0 {
            continue;
        }
        let most = widest(_mm256_and_si256(counts, _mm256_castps_si256(moved)));
        let n = _mm256_cvtepi32_ps(counts);
        // A pixel's sum in four lanes (three channels and a zero), two pixels a vector.
        let mut sums = [_mm256_setzero_ps(); LANES / 2];
        for i in 0..most {
            let taking = _mm256_castsi256_ps(_mm256_cmpgt_epi32(counts, _mm256_set1_epi32(i)));
            let taking = _mm256_and_ps(taking, moved);
            let t = _mm256_div_ps(splat(i as f32), n);
            let x = _mm256_sub_ps(sx, _mm256_mul_ps(dx, t));
            let y = _mm256_sub_ps(sy, _mm256_mul_ps(dy, t));
            add_bilinear(m, src, (x, y), taking, &mut sums);
        }
        let scale = _mm256_div_ps(splat(1.0), n);
        for (pair, sum) in sums.into_iter().enumerate() {
            let value = _mm256_add_ps(_mm256_mul_ps(sum, spread(scale, pair)), splat(0.5));
            // `as u8` of each value: truncated, then saturated (NaN's i32::MIN gives 0).
            let ints = _mm256_cvttps_epi32(value);
            let ints = _mm256_min_epi32(_mm256_max_epi32(ints, _mm256_set1_epi32(0)), {
                _mm256_set1_epi32(255)
            });
            let mut bytes = [0i32; LANES];
            // SAFETY: `bytes` holds eight i32.
            unsafe { _mm256_storeu_si256(bytes.as_mut_ptr().cast(), ints) };
            for half in 0..2 {
                let l = 2 * pair + half;
                if moved_bits & (1 << l) != 0 {
                    let px = &mut out[(u0 + l) * 3..(u0 + l) * 3 + 3];
                    for (c, byte) in px.iter_mut().enumerate() {
                        *byte = bytes[4 * half + c] as u8;
                    }
                }
            }
        }
    }
}

/// The largest of eight lanes.
#[target_feature(enable = "avx2")]
#[inline]
fn widest(v: __m256i) -> i32 {
    let v = _mm256_max_epi32(v, _mm256_permute2x128_si256::<1>(v, v));
    let v = _mm256_max_epi32(v, _mm256_shuffle_epi32::<0b0100_1110>(v));
    let v = _mm256_max_epi32(v, _mm256_shuffle_epi32::<0b1011_0001>(v));
    _mm256_cvtsi256_si32(v)
}

/// Lanes `2 * pair` and `2 * pair + 1` of `v`, each repeated four times: a value per pixel
/// spread over the pixel's four channel lanes.
#[target_feature(enable = "avx2")]
#[inline]
fn spread(v: __m256, pair: usize) -> __m256 {
    let (low, high) = (2 * pair as i32, 2 * pair as i32 + 1);
    _mm256_permutevar8x32_ps(v, _mm256_setr_epi32(low, low, low, low, high, high, high, high))
}

/// [`sample_count`] of each lane's smear `(dx, dy)`: `ceil` of the length in f64, clamped to
/// `1..=MAX_SAMPLES`, with the lanes whose length lies within [`HAIR`] of a whole number handed
/// to `sample_count` itself. A zero length (ceil 0) clamps to 1 and a long one to
/// `MAX_SAMPLES`, as `sample_count`'s own early answers.
#[target_feature(enable = "avx2")]
fn sample_counts(dx: __m256, dy: __m256) -> __m256i {
    let dxs = [_mm256_cvtps_pd(_mm256_castps256_ps128(dx)), _mm256_cvtps_pd(high_half(dx))];
    let dys = [_mm256_cvtps_pd(_mm256_castps256_ps128(dy)), _mm256_cvtps_pd(high_half(dy))];
    let abs = _mm256_castsi256_pd(_mm256_set1_epi64x(i64::MAX));
    let mut near_bits = 0;
    let mut counts = [_mm_setzero_si128(); 2];
    for (h, count) in counts.iter_mut().enumerate() {
        let squared = _mm256_add_pd(_mm256_mul_pd(dxs[h], dxs[h]), _mm256_mul_pd(dys[h], dys[h]));
        let length = _mm256_sqrt_pd(squared);
        let whole = _mm256_round_pd::<{ _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC }>(length);
        let off = _mm256_and_pd(_mm256_sub_pd(length, whole), abs);
        let near = _mm256_cmp_pd::<_CMP_LT_OQ>(off, _mm256_set1_pd(HAIR));
        near_bits |= _mm256_movemask_pd(near) << (4 * h);
        let clamped = _mm256_min_pd(
            _mm256_max_pd(_mm256_ceil_pd(length), _mm256_set1_pd(1.0)),
            _mm256_set1_pd(MAX_SAMPLES as f64),
        );
        *count = _mm256_cvtpd_epi32(clamped);
    }
    let joined = _mm256_set_m128i(counts[1], counts[0]);
    if near_bits == 0 {
        return joined;
    }
    let mut lanes = [0i32; LANES];
    let (mut xs, mut ys) = ([0f32; LANES], [0f32; LANES]);
    // SAFETY: each array holds eight 32-bit values.
    unsafe {
        _mm256_storeu_si256(lanes.as_mut_ptr().cast(), joined);
        _mm256_storeu_ps(xs.as_mut_ptr(), dx);
        _mm256_storeu_ps(ys.as_mut_ptr(), dy);
    }
    for l in (0..LANES).filter(|l| near_bits & (1 << l) != 0) {
        lanes[l] = sample_count(xs[l], ys[l]) as i32;
    }
    // SAFETY: `lanes` holds eight i32.
    unsafe { _mm256_loadu_si256(lanes.as_ptr().cast()) }
}

/// Lanes 4 to 7.
#[target_feature(enable = "avx2")]
#[inline]
fn high_half(v: __m256) -> __m128 {
    _mm256_extractf128_ps::<1>(v)
}

/// Adds the painted image at `(x, y)`, read as [`Motion::sample`] reads it, to each pixel's
/// sum in `sums` (two pixels a vector, as [`spread`] lays them) where `taking` is set.
///
/// The texels are loaded whole (a pixel's channels are one 16-byte texel): a gather per channel
/// and corner was three times the loads, and Zen 3 runs a gather's loads one by one.
///
#[target_feature(enable = "avx2")]
fn add_bilinear(
    m: &Motion,
    src: &[Texel; WIDTH * HEIGHT],
    (x, y): (__m256, __m256),
    taking: __m256,
    sums: &mut [__m256; LANES / 2],
) {
    let splat = _mm256_set1_ps;
    let x = _mm256_min_ps(_mm256_max_ps(_mm256_sub_ps(x, splat(0.5)), splat(0.0)), {
        splat((WIDTH - 1) as f32)
    });
    let y = _mm256_max_ps(_mm256_sub_ps(y, splat(0.5)), splat(0.0));
    // Kept off the hood: only samples below the hood's highest point need their column's row.
    let y = if _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(y, splat(m.lowest_anywhere))) == 0 {
        y
    } else {
        let column = index_below(_mm256_add_ps(x, splat(0.5)), WIDTH - 1);
        // SAFETY: `column` is at most WIDTH - 1, and `lowest` holds WIDTH values.
        _mm256_min_ps(y, unsafe { gather(m.lowest.as_ptr(), column) })
    };
    let (x0, y0) = (index_below(x, WIDTH - 1), index_below(y, HEIGHT - 1));
    let one = _mm256_set1_epi32(1);
    let x1 = _mm256_min_epu32(_mm256_add_epi32(x0, one), _mm256_set1_epi32(WIDTH as i32 - 1));
    let y1 = _mm256_min_epu32(_mm256_add_epi32(y0, one), _mm256_set1_epi32(HEIGHT as i32 - 1));
    let fx = _mm256_sub_ps(x, _mm256_cvtepi32_ps(x0));
    let fy = _mm256_sub_ps(y, _mm256_cvtepi32_ps(y0));
    let width = _mm256_set1_epi32(WIDTH as i32);
    let (upper, lower) = (_mm256_mullo_epi32(y0, width), _mm256_mullo_epi32(y1, width));
    let mut corners = [[0u32; LANES]; 4];
    for (corner, index) in corners.iter_mut().zip([
        _mm256_add_epi32(upper, x0),
        _mm256_add_epi32(upper, x1),
        _mm256_add_epi32(lower, x0),
        _mm256_add_epi32(lower, x1),
    ]) {
        // SAFETY: `corner` holds eight u32.
        unsafe { _mm256_storeu_si256(corner.as_mut_ptr().cast(), index) };
    }
    let texel = |corner: usize, l: usize| {
        let at = corners[corner][l] as usize;
        debug_assert!(at < WIDTH * HEIGHT);
        // SAFETY: each index is a row below HEIGHT times WIDTH plus a column below WIDTH.
        unsafe { src.get_unchecked(at) }.vector()
    };
    for (pair, sum) in sums.iter_mut().enumerate() {
        let (l, h) = (2 * pair, 2 * pair + 1);
        let [a, b, d, e] =
            std::array::from_fn(|corner| _mm256_set_m128(texel(corner, h), texel(corner, l)));
        let (fx, fy) = (spread(fx, pair), spread(fy, pair));
        let top = _mm256_add_ps(a, _mm256_mul_ps(_mm256_sub_ps(b, a), fx));
        let bottom = _mm256_add_ps(d, _mm256_mul_ps(_mm256_sub_ps(e, d), fx));
        let sample = _mm256_add_ps(top, _mm256_mul_ps(_mm256_sub_ps(bottom, top), fy));
        *sum = _mm256_blendv_ps(*sum, _mm256_add_ps(*sum, sample), spread(taking, pair));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[target_feature(enable = "avx2")]
    fn vector_counts(dx: &[f32; LANES], dy: &[f32; LANES]) -> [i32; LANES] {
        let mut out = [0i32; LANES];
        let counts = sample_counts(load(dx, 0), load(dy, 0));
        // SAFETY: `out` holds eight i32.
        unsafe { _mm256_storeu_si256(out.as_mut_ptr().cast(), counts) };
        out
    }

    /// Eight lanes' counts from [`sample_counts`] (AVX2 present, else none to compare).
    fn counts(dx: [f32; LANES], dy: [f32; LANES]) -> Option<[i32; LANES]> {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return None;
        }
        // SAFETY: AVX2 was detected above.
        Some(unsafe { vector_counts(&dx, &dy) })
    }

    #[test]
    fn the_vector_counts_are_the_scalar_counts() {
        if std::env::var_os("CI").is_some() {
            assert!(std::arch::is_x86_feature_detected!("avx2"), "CI runs on CPUs with AVX2");
        }
        let mut rng = crate::sim::rng::SplitMix64::new(0x9e37_79b9_7f4a_7c15);
        let mut next = || rng.range(-12.0, 12.0) as f32;
        let mut cases: Vec<([f32; LANES], [f32; LANES])> = (0..20_000)
            .map(|_| (std::array::from_fn(|_| next()), std::array::from_fn(|_| next())))
            .collect();
        // Lengths on and a hair either side of whole numbers, where the scalar pass asks libm.
        for n in 0..=9u8 {
            let whole = f32::from(n);
            let dx = [
                whole,
                whole.next_up(),
                whole.next_down(),
                whole + 1e-6,
                whole - 1e-6,
                0.0,
                3.0,
                0.0,
            ];
            let dy = [0.0, 1e-4, -3e-4, 0.0, 0.0, whole, 4.0, 0.0];
            cases.push((dx, dy));
        }
        for (dx, dy) in cases {
            let Some(got) = counts(dx, dy) else { return };
            let want: [i32; LANES] = std::array::from_fn(|l| sample_count(dx[l], dy[l]) as i32);
            assert_eq!(got, want, "dx {dx:?}, dy {dy:?}");
        }
    }
}

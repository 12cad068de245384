//! The ground map read for eight pixels at a time, with AVX2 (detected at run time).
//!
//! [`GroundMap::sample`] is a chain of conversions and integer steps per pixel; here each step
//! runs on eight pixels of a row, the four cells of each fetched by gathers. The arithmetic is
//! the scalar sample's, lane by lane: the same f32 operations for the cell position, and the
//! same integer blend of the cells' bytes (the scalar code packs the four bytes of a cell into
//! 16-bit lanes of one integer, where no lane can carry into the next; here each byte has a
//! 32-bit lane of its own). A pixel whose position falls outside the lap after the one wrap
//! (which the map's own sizes rule out) is handed to the scalar sample.
#![expect(unsafe_code, reason = "AVX2 intrinsics and gathers at indices clamped into the map")]

use std::arch::x86_64::{
    __m256, __m256i, _CMP_GE_OQ, _CMP_LT_OQ, _CMP_NGE_UQ, _CMP_NLT_UQ, _CMP_UNORD_Q,
    _mm256_add_epi32, _mm256_add_ps, _mm256_and_ps, _mm256_and_si256, _mm256_andnot_si256,
    _mm256_blendv_ps, _mm256_cmp_ps, _mm256_cmpeq_epi32, _mm256_cvtepi32_ps, _mm256_cvttps_epi32,
    _mm256_i32gather_epi32, _mm256_loadu_ps, _mm256_max_epi32, _mm256_min_epi32,
    _mm256_movemask_ps, _mm256_mul_ps, _mm256_mullo_epi32, _mm256_or_ps, _mm256_permute2f128_ps,
    _mm256_set1_epi32, _mm256_set1_ps, _mm256_shuffle_ps, _mm256_srli_epi32, _mm256_srlv_epi32,
    _mm256_storeu_ps, _mm256_sub_epi32, _mm256_sub_ps, _mm256_unpackhi_ps, _mm256_unpacklo_ps,
};

use super::{GroundMap, GroundSample, Level, MapRow};

/// Pixels a step works on.
const LANES: usize = 8;

/// Samples the row's whole groups of eight pixels into `out` when this CPU has AVX2, returning
/// how many pixels it did (the rest are the caller's); 0 without AVX2.
pub(super) fn sample_row(
    map: &GroundMap,
    row: &MapRow,
    level: usize,
    out: &mut [GroundSample],
) -> usize {
    let l = &map.levels[level];
    if !std::arch::is_x86_feature_detected!("avx2") || l.cols < 2 || l.rows < 1 {
        return 0;
    }
    let whole = out.len() / LANES * LANES;
    for first in (0..whole).step_by(LANES) {
        // SAFETY: AVX2 was detected above; the group lies in the row (`first + 8 <= whole`).
        unsafe { sample_group(map, l, row, level, first, &mut out[first..first + LANES]) };
    }
    whole
}

/// The eight pixels from `first`.
#[target_feature(enable = "avx2")]
fn sample_group(
    map: &GroundMap,
    l: &Level,
    row: &MapRow,
    level: usize,
    first: usize,
    out: &mut [GroundSample],
) {
    let splat = _mm256_set1_ps;
    let int = _mm256_set1_epi32;
    let (s_in, d_in) = (&row.s[first..first + LANES], &row.d[first..first + LANES]);
    // SAFETY: each slice holds eight floats.
    let (s, d) = unsafe { (_mm256_loadu_ps(s_in.as_ptr()), _mm256_loadu_ps(d_in.as_ptr())) };
    let x = _mm256_sub_ps(_mm256_mul_ps(_mm256_sub_ps(d, splat(map.d_min)), splat(l.per_d)), {
        splat(0.5)
    });
    // Off the map across: nothing there. (A NaN passes, as it does the scalar test.)
    let inside = _mm256_and_ps(
        _mm256_cmp_ps::<_CMP_NLT_UQ>(x, splat(0.0)),
        _mm256_cmp_ps::<_CMP_NGE_UQ>(x, splat((l.cols - 1) as f32)),
    );
    let rows = splat(l.rows as f32);
    let y = _mm256_sub_ps(_mm256_mul_ps(s, splat(l.per_s)), splat(0.5));
    let below = _mm256_cmp_ps::<_CMP_LT_OQ>(y, splat(0.0));
    let above = _mm256_cmp_ps::<_CMP_GE_OQ>(y, rows);
    let y = _mm256_blendv_ps(
        _mm256_blendv_ps(y, _mm256_sub_ps(y, rows), above),
        _mm256_add_ps(y, rows),
        below,
    );
    // Still outside the lap after the one wrap, or not a number: the scalar sample's
    // saturating conversions decide.
    let astray = _mm256_or_ps(
        _mm256_or_ps(
            _mm256_cmp_ps::<_CMP_NGE_UQ>(y, splat(0.0)),
            _mm256_cmp_ps::<_CMP_NLT_UQ>(y, rows),
        ),
        _mm256_cmp_ps::<_CMP_UNORD_Q>(x, x),
    );
    let xi =
        _mm256_min_epi32(_mm256_max_epi32(_mm256_cvttps_epi32(x), int(0)), int(l.cols as i32 - 2));
    let yi =
        _mm256_min_epi32(_mm256_max_epi32(_mm256_cvttps_epi32(y), int(0)), int(l.rows as i32 - 1));
    let fx = _mm256_sub_ps(x, _mm256_cvtepi32_ps(xi));
    let fy = _mm256_sub_ps(y, _mm256_cvtepi32_ps(yi));
    let weight = |f: __m256| {
        let w = _mm256_cvttps_epi32(_mm256_mul_ps(f, splat(256.0)));
        _mm256_min_epi32(_mm256_max_epi32(w, int(0)), int(256))
    };
    let (wx, wy) = (weight(fx), weight(fy));
    let r0 = _mm256_mullo_epi32(yi, int(l.cols as i32));
    let last_row = _mm256_cmpeq_epi32(yi, int(l.rows as i32 - 1));
    let r1 = _mm256_andnot_si256(last_row, _mm256_add_epi32(r0, int(l.cols as i32)));
    // A cell's four bytes as one little-endian i32 (byte 0 lowest), as the scalar blend packs
    // them; a gather's elements need no alignment.
    #[expect(clippy::cast_ptr_alignment, reason = "gathers read unaligned elements")]
    let cells = l.cells.as_ptr().cast::<i32>();
    // SAFETY: rows are below `l.rows` and columns below `l.cols - 1`, so every index (and the
    // one after it, in the same row) is a cell of the level.
    let [c00, c01, c10, c11] = unsafe {
        let at = |row: __m256i, column: __m256i| {
            _mm256_i32gather_epi32::<4>(cells, _mm256_add_epi32(row, column))
        };
        let next = _mm256_add_epi32(xi, int(1));
        [at(r0, xi), at(r0, next), at(r1, xi), at(r1, next)]
    };
    let mix = |a: __m256i, b: __m256i, w: __m256i| {
        let sum = _mm256_add_epi32(
            _mm256_mullo_epi32(a, _mm256_sub_epi32(int(256), w)),
            _mm256_mullo_epi32(b, w),
        );
        _mm256_srli_epi32::<8>(sum)
    };
    let byte =
        |cell: __m256i, k: i32| _mm256_and_si256(_mm256_srlv_epi32(cell, int(8 * k)), int(0xFF));
    let channel = |k: i32| {
        let top = mix(byte(c00, k), byte(c01, k), wx);
        let bottom = mix(byte(c10, k), byte(c11, k), wx);
        _mm256_mul_ps(_mm256_cvtepi32_ps(mix(top, bottom, wy)), splat(1.0 / 255.0))
    };
    let vectors = [
        channel(0),
        _mm256_mul_ps(_mm256_sub_ps(channel(1), splat(0.5)), splat(0.5)),
        channel(2),
        channel(3),
    ];
    let inside_bits = _mm256_movemask_ps(inside);
    let astray_bits = _mm256_movemask_ps(_mm256_and_ps(astray, inside));
    if inside_bits == 0xFF
        && astray_bits == 0
        && row.on_field[first..first + LANES].iter().all(|&on| on)
    {
        store_samples(vectors, out);
        return;
    }
    let mut channels = [[0f32; LANES]; 4];
    for (channel, v) in channels.iter_mut().zip(vectors) {
        // SAFETY: `channel` holds eight floats.
        unsafe { _mm256_storeu_ps(channel.as_mut_ptr(), v) };
    }
    for (lane, slot) in out.iter_mut().enumerate() {
        let k = first + lane;
        *slot = if !row.on_field[k] || inside_bits & (1 << lane) == 0 {
            GroundSample::NONE
        } else if astray_bits & (1 << lane) != 0 {
            map.sample(row.s[k], row.d[k], level)
        } else {
            GroundSample {
                shadow: channels[0][lane],
                tone: channels[1][lane],
                paint: channels[2][lane],
                puddle: channels[3][lane],
            }
        };
    }
}

/// Eight samples, given as one register a field, into `out`: a transpose of the four
/// registers into eight samples of four floats (the sample is `repr(C)`).
#[target_feature(enable = "avx2")]
fn store_samples(fields: [__m256; 4], out: &mut [GroundSample]) {
    assert_eq!(out.len(), LANES);
    let [shadow, tone, paint, puddle] = fields;
    let (low_st, high_st) = (_mm256_unpacklo_ps(shadow, tone), _mm256_unpackhi_ps(shadow, tone));
    let (low_pq, high_pq) = (_mm256_unpacklo_ps(paint, puddle), _mm256_unpackhi_ps(paint, puddle));
    // Samples 0 and 4, 1 and 5, 2 and 6, 3 and 7, one a half.
    let pairs = [
        _mm256_shuffle_ps::<0x44>(low_st, low_pq),
        _mm256_shuffle_ps::<0xEE>(low_st, low_pq),
        _mm256_shuffle_ps::<0x44>(high_st, high_pq),
        _mm256_shuffle_ps::<0xEE>(high_st, high_pq),
    ];
    let ordered = [
        _mm256_permute2f128_ps::<0x20>(pairs[0], pairs[1]),
        _mm256_permute2f128_ps::<0x20>(pairs[2], pairs[3]),
        _mm256_permute2f128_ps::<0x31>(pairs[0], pairs[1]),
        _mm256_permute2f128_ps::<0x31>(pairs[2], pairs[3]),
    ];
    let floats = out.as_mut_ptr().cast::<f32>();
    for (k, v) in ordered.into_iter().enumerate() {
        // SAFETY: `out` holds eight samples of four floats: 32 floats, eight a store.
        unsafe { _mm256_storeu_ps(floats.add(8 * k), v) };
    }
}

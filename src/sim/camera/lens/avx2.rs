//! A strip's row developed and written out eight pixels at a time, with AVX2 (detected at run
//! time): exposure, white balance, vignetting and noise, the bytes, and the motion pass's texels.
//!
//! The row's floats are read as they lie (three channels a pixel), so eight pixels are three
//! registers. A pixel's gain and fall-off are spread to its three channels by permutes, its
//! noise is the table's 24 bytes for the eight pixels (the table is stored in the order a row
//! reads it), and every lane does the scalar pass's f32 operations in their order. The bytes
//! are [`channel_byte`]'s: clamped first, a value in 0..=255 is floored by truncation.
//!
//! [`channel_byte`]: super::super::channel_byte
#![expect(unsafe_code, reason = "AVX2 intrinsics on slices whose lengths are checked")]

use std::arch::x86_64::{
    __m256, __m256i, _mm_loadl_epi64, _mm_setr_epi8, _mm_shuffle_epi8, _mm_storel_epi64,
    _mm_storeu_si128, _mm256_add_ps, _mm256_castsi256_si128, _mm256_cvtepi8_epi32,
    _mm256_cvtepi32_ps, _mm256_cvtepu8_epi32, _mm256_cvttps_epi32, _mm256_extracti128_si256,
    _mm256_loadu_ps, _mm256_max_ps, _mm256_min_ps, _mm256_mul_ps, _mm256_packus_epi16,
    _mm256_packus_epi32, _mm256_permutevar8x32_epi32, _mm256_permutevar8x32_ps, _mm256_set1_ps,
    _mm256_setr_epi32, _mm256_setr_ps, _mm256_storeu_ps, _mm256_sub_ps,
};

use super::{HEIGHT, NOISE_TABLE, NOISE_UNIT, STRIDE_INVERSE, Sensor, WIDTH, noise_along_stride};
use crate::sim::camera::motion::Texel;

/// Pixels a step works on.
const LANES: usize = 8;

/// Develops and writes out the row's whole groups of eight pixels when this CPU has AVX2,
/// returning how many pixels it did (the rest are the caller's); 0 without AVX2. The row's
/// veil must be on it already.
pub(super) fn finish_row(
    sensor: &Sensor,
    v: usize,
    first: usize,
    row: &mut [[f32; 3]],
    rgb: &mut [u8],
    texels: &mut [Texel],
) -> usize {
    if !std::arch::is_x86_feature_detected!("avx2") {
        return 0;
    }
    let n = row.len();
    assert!(rgb.len() == 3 * n && (texels.is_empty() || texels.len() == n), "one per pixel");
    assert!(first + n <= WIDTH && v < HEIGHT, "the row lies in the image");
    let whole = n / LANES * LANES;
    // SAFETY: AVX2 was detected above; the lengths are checked above.
    unsafe { finish_groups(sensor, v, first, whole, row, rgb, texels) }
}

/// The row's first `whole` pixels, a group of eight at a time; returns how many it did.
#[target_feature(enable = "avx2")]
fn finish_groups(
    sensor: &Sensor,
    v: usize,
    first: usize,
    whole: usize,
    row: &mut [[f32; 3]],
    rgb: &mut [u8],
    texels: &mut [Texel],
) -> usize {
    let splat = _mm256_set1_ps;
    let vf = v as f32 + 0.5;
    let y = (vf - HEIGHT as f32 / 2.0) / (HEIGHT as f32 / 2.0);
    let row_r2 = 0.5 * y * y;
    let edge = 0.6 * sensor.vignette;
    let table = noise_along_stride();
    let start = (v * WIDTH + first) as u64 + sensor.noise_seed * STRIDE_INVERSE;
    let scale = splat(sensor.noise * NOISE_UNIT);
    let [r, g, b] = sensor.gain;
    // The gains of three registers of pixels, channel by channel.
    let gains = [
        _mm256_setr_ps(r, g, b, r, g, b, r, g),
        _mm256_setr_ps(b, r, g, b, r, g, b, r),
        _mm256_setr_ps(g, b, r, g, b, r, g, b),
    ];
    // Which of eight pixels each channel of three registers belongs to.
    let spread = [
        _mm256_setr_epi32(0, 0, 0, 1, 1, 1, 2, 2),
        _mm256_setr_epi32(2, 3, 3, 3, 4, 4, 4, 5),
        _mm256_setr_epi32(5, 5, 6, 6, 6, 7, 7, 7),
    ];
    for p in (0..whole).step_by(LANES) {
        let j = ((start + p as u64) as usize) & (NOISE_TABLE - 1);
        if sensor.active && j + LANES > NOISE_TABLE {
            // The group's noise wraps round the table's end: one pixel at a time.
            let texels = if texels.is_empty() { &mut [] } else { &mut texels[..p + LANES] };
            let (row, rgb) = (&mut row[..p + LANES], &mut rgb[..3 * (p + LANES)]);
            sensor.finish_portable(v, first, p, row, rgb, texels);
            continue;
        }
        let floats = row[p..p + LANES].as_flattened_mut();
        // SAFETY: `floats` holds 24 floats.
        let mut channels = unsafe {
            let at = floats.as_ptr();
            [_mm256_loadu_ps(at), _mm256_loadu_ps(at.add(8)), _mm256_loadu_ps(at.add(16))]
        };
        if sensor.active {
            let columns = &sensor.column_r2[first + p..first + p + LANES];
            // SAFETY: `columns` holds eight floats.
            let x2 = unsafe { _mm256_loadu_ps(columns.as_ptr()) };
            let r2 = _mm256_add_ps(x2, splat(row_r2));
            let fall = _mm256_sub_ps(splat(1.0), _mm256_mul_ps(_mm256_mul_ps(splat(edge), r2), r2));
            let noise = table[j..j + LANES].as_flattened();
            for (k, channel) in channels.iter_mut().enumerate() {
                let bytes = &noise[8 * k..8 * k + 8];
                // SAFETY: `bytes` holds eight bytes.
                let n = unsafe { _mm256_cvtepi8_epi32(_mm_loadl_epi64(bytes.as_ptr().cast())) };
                let fall = _mm256_permutevar8x32_ps(fall, spread[k]);
                let gained = _mm256_mul_ps(_mm256_mul_ps(*channel, gains[k]), fall);
                *channel = _mm256_add_ps(gained, _mm256_mul_ps(scale, _mm256_cvtepi32_ps(n)));
            }
            // The row is left developed, as the scalar pass leaves it.
            for (k, channel) in channels.iter().enumerate() {
                // SAFETY: `floats` holds 24 floats.
                unsafe { _mm256_storeu_ps(floats.as_mut_ptr().add(8 * k), *channel) };
            }
        }
        let bytes = pack([byte(channels[0]), byte(channels[1]), byte(channels[2])]);
        rgb[3 * p..3 * p + 3 * LANES].copy_from_slice(&bytes[..3 * LANES]);
        if !texels.is_empty() {
            to_texels(&bytes, &mut texels[p..p + LANES]);
        }
    }
    whole
}

/// [`channel_byte`] of eight values, one a 32-bit lane.
///
/// [`channel_byte`]: super::super::channel_byte
#[inline]
#[target_feature(enable = "avx2")]
fn byte(x: __m256) -> __m256i {
    let y = _mm256_add_ps(_mm256_mul_ps(x, _mm256_set1_ps(255.0)), _mm256_set1_ps(0.5));
    // `max` returns its second operand for a NaN, so a NaN becomes 0 as in the scalar code.
    let clamped = _mm256_min_ps(_mm256_max_ps(y, _mm256_set1_ps(0.0)), _mm256_set1_ps(255.0));
    _mm256_cvttps_epi32(clamped)
}

/// Three registers of bytes (one a 32-bit lane) as 24 bytes in order, and eight to spare.
#[inline]
#[target_feature(enable = "avx2")]
fn pack(b: [__m256i; 3]) -> [u8; 32] {
    // Packing works within 128-bit halves; the permute puts the halves' pieces in order.
    let words =
        _mm256_packus_epi16(_mm256_packus_epi32(b[0], b[1]), _mm256_packus_epi32(b[2], b[2]));
    let ordered = _mm256_permutevar8x32_epi32(words, _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7));
    let mut out = [0u8; 32];
    // SAFETY: `out` holds 32 bytes; the stores write 16 and then 8 at offset 16.
    unsafe {
        _mm_storeu_si128(out.as_mut_ptr().cast(), _mm256_castsi256_si128(ordered));
        _mm_storel_epi64(out.as_mut_ptr().add(16).cast(), _mm256_extracti128_si256::<1>(ordered));
    }
    out
}

/// Eight pixels' bytes (24 of `bytes`) as texels, two pixels a register.
#[inline]
#[target_feature(enable = "avx2")]
fn to_texels(bytes: &[u8; 32], out: &mut [Texel]) {
    assert_eq!(out.len(), LANES);
    // Two pixels' six bytes, each channel to its own lane and a zero in the fourth.
    let two = _mm_setr_epi8(0, 1, 2, -1, 3, 4, 5, -1, 0, 0, 0, 0, 0, 0, 0, 0);
    let floats = out.as_mut_ptr().cast::<f32>();
    for pair in 0..LANES / 2 {
        // SAFETY: the eight bytes from `6 * pair` lie in `bytes` (at most 26 of 32); the texels
        // are four f32s each, so a pair is eight floats of `out`.
        unsafe {
            let six = _mm_loadl_epi64(bytes.as_ptr().add(6 * pair).cast());
            let lanes = _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(_mm_shuffle_epi8(six, two)));
            _mm256_storeu_ps(floats.add(8 * pair), lanes);
        }
    }
}

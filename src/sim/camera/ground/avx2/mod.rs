//! A ground row's two passes eight pixels at a time, with AVX2 (detected at run time).
//!
//! Most of a row is one of three surfaces: asphalt between the lines, grass between the kerbs
//! and the end of the run-off, and the ground off the field. Those pixels are shaded here with
//! the scalar passes' f32 operations in their order (no fused multiply-add), the textures'
//! four texels fetched by gathers; a pixel near a line, a kerb or the run-off's edge is handed
//! to the scalar [`surface_colour`]. The light, rain and fog are the same few operations for
//! every pixel, so that pass takes all of them.
#![expect(unsafe_code, reason = "AVX2 intrinsics and gathers at indices masked into their lists")]

mod classes;
mod lines;

use classes::{Across, Classes, classify};

use std::arch::x86_64::{
    __m256, __m256i, _CMP_GE_OQ, _CMP_NLE_UQ, _mm256_add_epi32, _mm256_add_ps, _mm256_and_si256,
    _mm256_blendv_ps, _mm256_cmp_ps, _mm256_cvtepi32_ps, _mm256_i32gather_ps, _mm256_loadu_ps,
    _mm256_movemask_ps, _mm256_mul_ps, _mm256_mullo_epi32, _mm256_set1_epi32, _mm256_set1_ps,
    _mm256_setr_epi32, _mm256_srli_epi32, _mm256_storeu_ps, _mm256_sub_ps,
};

use super::super::ground_map::GroundSample;
use super::super::texture::{MipLevel, TexelPos};
use super::CornerRow;
use super::surface::{ASPHALT, BARE_EARTH, GRASS, Planes, ROUGH, RowPaint, surface_colour};

/// Pixels a step works on.
const LANES: usize = 8;

/// Fields of a `GroundSample`, as offsets in floats (it is `repr(C)`: shadow, tone, paint and
/// puddle). The shadows come to the light pass as a list of their own.
const TONE: i32 = 1;
const PAINT: i32 = 2;
const PUDDLE: i32 = 3;
const _: () = assert!(size_of::<GroundSample>() == 16);

/// The surfaces of the row's whole groups of eight pixels into `out` when this CPU has AVX2,
/// returning how many pixels it did (the rest are the caller's); 0 without AVX2.
pub(super) fn surfaces(
    p: &RowPaint<'_>,
    top: &CornerRow,
    bottom: &CornerRow,
    ground: &[GroundSample],
    out: &mut Planes,
) -> usize {
    if !std::arch::is_x86_feature_detected!("avx2") {
        return 0;
    }
    let Some(across) = Across::of(p) else { return 0 };
    let n = ground.len();
    assert!(top.len() > n && bottom.len() > n && out.0.iter().all(|c| c.len() >= n));
    let whole = n / LANES * LANES;
    for first in (0..whole).step_by(LANES) {
        // SAFETY: AVX2 was detected above; the group and the corner after it lie in the lists
        // (checked above).
        unsafe { surface_group(p, &across, top, bottom, ground, first, out) };
    }
    whole
}

/// Bilinear samples of one texture level at eight fixed-point positions, as
/// [`MipLevel::sample_at`] takes them.
#[target_feature(enable = "avx2")]
fn sample(level: &MipLevel<'_>, x: __m256i, y: __m256i) -> __m256 {
    let (texels, size) = level.texels();
    let int = _mm256_set1_epi32;
    let mask = int(size as i32 - 1);
    let xi = _mm256_and_si256(_mm256_srli_epi32::<16>(x), mask);
    let yi = _mm256_and_si256(_mm256_srli_epi32::<16>(y), mask);
    let fraction = |v: __m256i| {
        _mm256_mul_ps(
            _mm256_cvtepi32_ps(_mm256_and_si256(v, int(0xFFFF))),
            _mm256_set1_ps(1.0 / 65536.0),
        )
    };
    let (tx, ty) = (fraction(x), fraction(y));
    let x1 = _mm256_and_si256(_mm256_add_epi32(xi, int(1)), mask);
    let y1 = _mm256_and_si256(_mm256_add_epi32(yi, int(1)), mask);
    let (r0, r1) =
        (_mm256_mullo_epi32(yi, int(size as i32)), _mm256_mullo_epi32(y1, int(size as i32)));
    debug_assert_eq!(texels.len(), size * size);
    // SAFETY: rows and columns are masked below the side, so every index is a texel.
    let [t00, t01, t10, t11] = unsafe {
        let at = |row: __m256i, column: __m256i| {
            _mm256_i32gather_ps::<4>(texels.as_ptr(), _mm256_add_epi32(row, column))
        };
        [at(r0, xi), at(r0, x1), at(r1, xi), at(r1, x1)]
    };
    let one = _mm256_set1_ps(1.0);
    let (ux, uy) = (_mm256_sub_ps(one, tx), _mm256_sub_ps(one, ty));
    let upper = _mm256_add_ps(_mm256_mul_ps(t00, ux), _mm256_mul_ps(t01, tx));
    let lower = _mm256_add_ps(_mm256_mul_ps(t10, ux), _mm256_mul_ps(t11, tx));
    _mm256_add_ps(_mm256_mul_ps(upper, uy), _mm256_mul_ps(lower, ty))
}

/// The fixed-point texture positions of the eight pixels from `first`.
#[target_feature(enable = "avx2")]
fn positions(at: TexelPos, step: TexelPos, first: usize) -> [__m256i; 2] {
    let [x, y] = at.advanced(step, first).fixed();
    let [sx, sy] = step.fixed();
    let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let along = |start: u32, by: u32| {
        _mm256_add_epi32(
            _mm256_set1_epi32(start.cast_signed()),
            _mm256_mullo_epi32(_mm256_set1_epi32(by.cast_signed()), lane),
        )
    };
    [along(x, sx), along(y, sy)]
}

/// One field of eight ground samples from `first`.
#[target_feature(enable = "avx2")]
fn field(ground: &[GroundSample], first: usize, offset: i32) -> __m256 {
    let index = _mm256_add_epi32(
        _mm256_mullo_epi32(_mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7), _mm256_set1_epi32(4)),
        _mm256_set1_epi32(offset),
    );
    let group = &ground[first..first + LANES];
    // SAFETY: the indices are the four floats of each of the group's eight samples.
    unsafe { _mm256_i32gather_ps::<4>(group.as_ptr().cast::<f32>(), index) }
}

/// The eight pixels from `first`.
#[target_feature(enable = "avx2")]
fn surface_group(
    p: &RowPaint<'_>,
    across: &Across,
    top: &CornerRow,
    bottom: &CornerRow,
    ground: &[GroundSample],
    first: usize,
    out: &mut Planes,
) {
    let splat = _mm256_set1_ps;
    let Classes { on, road, lawn, lined, extent } = classify(across, top, bottom, first);
    let road_bits = _mm256_movemask_ps(road);
    let lawn_bits = _mm256_movemask_ps(lawn);
    let lined_bits = _mm256_movemask_ps(lined);
    let on_bits = _mm256_movemask_ps(on);
    let mut planes = [splat(0.0); 3];
    if road_bits | lined_bits != 0 {
        let [x, y] = positions(p.at.asphalt, p.step.asphalt, first);
        let n = _mm256_add_ps(
            _mm256_mul_ps(splat(0.07), sample(&p.asphalt, x, y)),
            field(ground, first, TONE),
        );
        for (c, plane) in planes.iter_mut().enumerate() {
            *plane = _mm256_add_ps(splat(ASPHALT[c]), n);
        }
    }
    if lawn_bits | lined_bits != 0 || on_bits != 0xFF {
        let [x, y] = positions(p.at.grass, p.step.grass, first);
        let texture = sample(&p.grass, x, y);
        let lerp =
            |a: f32, b: f32, t: __m256| _mm256_add_ps(splat(a), _mm256_mul_ps(splat(b - a), t));
        if lawn_bits | lined_bits != 0 {
            let t = _mm256_add_ps(splat(0.5), _mm256_mul_ps(splat(0.5), texture));
            let (tone, left) = (field(ground, first, TONE), field(ground, first, PAINT));
            let fresh = _mm256_cmp_ps::<_CMP_GE_OQ>(left, splat(1.0));
            let mut grass = [splat(0.0); 3];
            for (c, g) in grass.iter_mut().enumerate() {
                let green = lerp(GRASS[c], ROUGH[c], t);
                let bare = splat(BARE_EARTH[c]);
                let worn = _mm256_add_ps(bare, _mm256_mul_ps(_mm256_sub_ps(green, bare), left));
                *g = _mm256_add_ps(_mm256_blendv_ps(worn, green, fresh), tone);
            }
            if lined_bits != 0 {
                let painted = lines::lined_road(across, &extent, grass, planes, left);
                for (plane, v) in planes.iter_mut().zip(painted) {
                    *plane = _mm256_blendv_ps(*plane, v, lined);
                }
            }
            for (plane, g) in planes.iter_mut().zip(grass) {
                *plane = _mm256_blendv_ps(*plane, g, lawn);
            }
        }
        if on_bits != 0xFF {
            let t = _mm256_add_ps(splat(0.6), _mm256_mul_ps(splat(0.4), texture));
            for (c, plane) in planes.iter_mut().enumerate() {
                *plane = _mm256_blendv_ps(lerp(GRASS[c], ROUGH[c], t), *plane, on);
            }
        }
    }
    for (plane, dst) in planes.iter().zip(out.0.iter_mut()) {
        let dst = &mut dst[first..first + LANES];
        // SAFETY: `dst` holds eight floats.
        unsafe { _mm256_storeu_ps(dst.as_mut_ptr(), *plane) };
    }
    let scalar = on_bits & !(road_bits | lawn_bits | lined_bits);
    for lane in (0..LANES).filter(|k| scalar & (1 << k) != 0) {
        let u = first + lane;
        out.set(u, surface_colour(p, top, bottom, u, &ground[u]));
    }
}

/// The light, rain and fog on the row's whole groups of eight pixels into `row` when this CPU
/// has AVX2, returning how many pixels it did; 0 without AVX2.
pub(super) fn light(
    p: &RowPaint<'_>,
    surfaces: &Planes,
    shadow: &[f32],
    ground: &[GroundSample],
    row: &mut [[f32; 3]],
) -> usize {
    if !std::arch::is_x86_feature_detected!("avx2") {
        return 0;
    }
    let n = row.len();
    assert!(ground.len() >= n && surfaces.0.iter().all(|c| c.len() >= n));
    assert!(
        !p.look.lit_by_sun || shadow.len() >= n,
        "a shadow a pixel when the sun lights the ground"
    );
    let whole = n / LANES * LANES;
    for first in (0..whole).step_by(LANES) {
        // SAFETY: AVX2 was detected above; the group lies in every list (checked above).
        unsafe { light_group(p, surfaces, shadow, ground, first, &mut row[first..first + LANES]) };
    }
    whole
}

/// The eight pixels from `first`.
#[target_feature(enable = "avx2")]
fn light_group(
    p: &RowPaint<'_>,
    surfaces: &Planes,
    shadow: &[f32],
    ground: &[GroundSample],
    first: usize,
    out: &mut [[f32; 3]],
) {
    let splat = _mm256_set1_ps;
    let look = p.look;
    let load = |v: &[f32]| {
        let s = &v[first..first + LANES];
        // SAFETY: `s` holds eight floats.
        unsafe { _mm256_loadu_ps(s.as_ptr()) }
    };
    let mut colour = [load(&surfaces.0[0]), load(&surfaces.0[1]), load(&surfaces.0[2])];
    if look.lit_by_sun {
        let k = _mm256_mul_ps(splat(look.shadow_depth), load(shadow));
        for (c, v) in colour.iter_mut().enumerate() {
            let (sun, shade) = (look.sunlit[c], look.shaded[c]);
            let light = _mm256_add_ps(splat(sun), _mm256_mul_ps(splat(shade - sun), k));
            *v = _mm256_mul_ps(*v, light);
        }
    }
    if look.world.rain > 0.0 {
        let rain = look.world.rain as f32;
        let k = splat(1.0 - 0.3 * rain);
        let puddle = field(ground, first, PUDDLE);
        let wet_through = _mm256_cmp_ps::<_CMP_NLE_UQ>(puddle, splat(0.0));
        let depth = _mm256_mul_ps(splat(0.7), puddle);
        for (c, v) in colour.iter_mut().enumerate() {
            let wet = _mm256_mul_ps(*v, k);
            let mirror = splat(look.sky_horizon[c] * 0.8);
            let pooled = _mm256_add_ps(wet, _mm256_mul_ps(_mm256_sub_ps(mirror, wet), depth));
            *v = _mm256_blendv_ps(wet, pooled, wet_through);
        }
    }
    let fog = splat(p.fog);
    let mut planes = [[0f32; LANES]; 3];
    for (c, (v, plane)) in colour.iter().zip(planes.iter_mut()).enumerate() {
        let fogged = _mm256_add_ps(*v, _mm256_mul_ps(_mm256_sub_ps(splat(look.haze[c]), *v), fog));
        // SAFETY: `plane` holds eight floats.
        unsafe { _mm256_storeu_ps(plane.as_mut_ptr(), fogged) };
    }
    for (k, px) in out.iter_mut().enumerate() {
        *px = [planes[0][k], planes[1][k], planes[2][k]];
    }
}

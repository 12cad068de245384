//! The road's lines for eight pixels that lie wholly on the road: the edge lines and the lane
//! dividers' dashes over the asphalt, as the scalar shading paints them. Such a pixel's run-off,
//! water and kerbs all cover nothing, so only the lines are left of the scalar pass's steps.

use std::arch::x86_64::{
    __m256, _CMP_GT_OQ, _mm256_add_ps, _mm256_blendv_ps, _mm256_cmp_ps, _mm256_cvtepi32_ps,
    _mm256_cvttps_epi32, _mm256_div_ps, _mm256_max_ps, _mm256_min_ps, _mm256_mul_ps,
    _mm256_set1_ps, _mm256_sub_ps,
};

use super::super::surface::{DASH_M, DASH_PERIOD_M, PAINT};
use super::classes::{Across, Extent};

/// The colour of eight pixels wholly on the road, from their grass and asphalt colours (the
/// scalar pass starts from the grass and blends the road over it at full cover) and how much
/// of the line paint is left.
#[target_feature(enable = "avx2")]
pub(super) fn lined_road(
    across: &Across,
    at: &Extent,
    grass: [__m256; 3],
    asphalt: [__m256; 3],
    paint_left: __m256,
) -> [__m256; 3] {
    let splat = _mm256_set1_ps;
    let hw = across.half_width;
    let cover = |a: f32, b: f32| coverage(a, b, at.d0, at.d1);
    let road = cover(-hw, hw);
    let mut colour: [__m256; 3] = std::array::from_fn(|c| {
        _mm256_add_ps(grass[c], _mm256_mul_ps(_mm256_sub_ps(asphalt[c], grass[c]), road))
    });
    let edge = _mm256_add_ps(cover(across.inner, hw), cover(-hw, across.inner_right));
    let amount = _mm256_mul_ps(_mm256_min_ps(edge, splat(1.0)), paint_left);
    paint_over(&mut colour, amount, _mm256_cmp_ps::<_CMP_GT_OQ>(edge, splat(0.0)));
    for &(lo, hi) in &across.paint[..across.count] {
        let crossing = cover(lo, hi);
        let along = periodic_coverage(DASH_PERIOD_M, DASH_M, at.s0, at.s1);
        let amount = _mm256_mul_ps(_mm256_mul_ps(crossing, along), paint_left);
        paint_over(&mut colour, amount, _mm256_cmp_ps::<_CMP_GT_OQ>(crossing, splat(0.0)));
    }
    colour
}

/// `colour` blended towards the line paint by `amount` in the lanes of `mask`.
#[inline]
#[target_feature(enable = "avx2")]
fn paint_over(colour: &mut [__m256; 3], amount: __m256, mask: __m256) {
    for (c, v) in colour.iter_mut().enumerate() {
        let painted =
            _mm256_add_ps(*v, _mm256_mul_ps(_mm256_sub_ps(_mm256_set1_ps(PAINT[c]), *v), amount));
        *v = _mm256_blendv_ps(*v, painted, mask);
    }
}

/// [`super::super::super::coverage`] for intervals wider than its point-sample limit, whose
/// ends are numbers: the same operations (`clamp` is `max` then `min` for a number).
#[inline]
#[target_feature(enable = "avx2")]
fn coverage(a: f32, b: f32, lo: __m256, hi: __m256) -> __m256 {
    let width = _mm256_sub_ps(hi, lo);
    let inside =
        _mm256_sub_ps(_mm256_min_ps(_mm256_set1_ps(b), hi), _mm256_max_ps(_mm256_set1_ps(a), lo));
    clamp01(_mm256_div_ps(inside, width))
}

/// [`super::super::super::periodic_coverage`] for intervals wider than its point-sample limit.
#[inline]
#[target_feature(enable = "avx2")]
fn periodic_coverage(period: f32, duty: f32, lo: __m256, hi: __m256) -> __m256 {
    let splat = _mm256_set1_ps;
    let integral = |x: __m256| {
        // `fast_floor`: truncate, and step down where that went up.
        let q = _mm256_div_ps(x, splat(period));
        let i = _mm256_cvtepi32_ps(_mm256_cvttps_epi32(q));
        let k =
            _mm256_blendv_ps(i, _mm256_sub_ps(i, splat(1.0)), _mm256_cmp_ps::<_CMP_GT_OQ>(i, q));
        let rest = _mm256_min_ps(_mm256_sub_ps(x, _mm256_mul_ps(k, splat(period))), splat(duty));
        _mm256_add_ps(_mm256_mul_ps(k, splat(duty)), rest)
    };
    let width = _mm256_sub_ps(hi, lo);
    clamp01(_mm256_div_ps(_mm256_sub_ps(integral(hi), integral(lo)), width))
}

#[inline]
#[target_feature(enable = "avx2")]
fn clamp01(x: __m256) -> __m256 {
    _mm256_min_ps(_mm256_max_ps(x, _mm256_set1_ps(0.0)), _mm256_set1_ps(1.0))
}

//! Which surface each of eight pixels shows, by the scalar shading's own tests on its four
//! corners: the thresholds across the road worked out as the scalar pass works them out, the
//! corners' validity, and the pixels' extent across the road and along the lap.
#![expect(unsafe_code, reason = "AVX2 loads from slices whose lengths are checked")]

use std::arch::x86_64::{
    __m256, _CMP_GE_OQ, _CMP_GT_OQ, _CMP_LT_OQ, _CMP_UNORD_Q, _mm_loadl_epi64, _mm256_add_ps,
    _mm256_and_ps, _mm256_andnot_ps, _mm256_blendv_ps, _mm256_castsi256_ps, _mm256_cmp_ps,
    _mm256_cmpgt_epi32, _mm256_cvtepu8_epi32, _mm256_loadu_ps, _mm256_max_ps, _mm256_min_ps,
    _mm256_or_ps, _mm256_set1_ps, _mm256_setzero_ps, _mm256_setzero_si256, _mm256_sub_ps,
};

use super::super::CornerRow;
use super::super::surface::{DIVIDER_M, EDGE_LINE_M, RowPaint};
use super::LANES;

/// Lane dividers a row's thresholds hold; a track with more lanes is shaded by the scalar pass.
const MAX_DIVIDERS: usize = 7;

/// The scalar pass's thresholds across the road, worked out as it works them out.
pub(super) struct Across {
    pub half_width: f32,
    /// The edge lines' inner edges, left and right.
    pub inner: f32,
    pub inner_right: f32,
    /// Per divider, the `d` range its paint covers.
    pub paint: [(f32, f32); MAX_DIVIDERS],
    /// Half the lap, beyond which two corners' `s` are taken across the lap's end.
    pub half_lap: f32,
    pub lap: f32,
    /// Per divider, the `d` range a pixel touches it in: above `.0` and below `.1`.
    pub dividers: [(f32, f32); MAX_DIVIDERS],
    pub count: usize,
    /// Grass from `curb_out` to `runoff_edge` on the left, and mirrored on the right.
    pub curb_out: f32,
    pub runoff_edge: f32,
    pub curb_out_right: f32,
}

impl Across {
    pub(super) fn of(p: &RowPaint<'_>) -> Option<Self> {
        let track = p.track;
        let hw = (track.width * 0.5) as f32;
        let lane_w = hw * 2.0 / track.lanes as f32;
        let count = track.lanes.saturating_sub(1) as usize;
        if count > MAX_DIVIDERS {
            return None;
        }
        let mut dividers = [(0.0, 0.0); MAX_DIVIDERS];
        let mut paint = [(0.0, 0.0); MAX_DIVIDERS];
        for k in 0..count {
            let at = hw - lane_w * (k + 1) as f32;
            dividers[k] = (at - DIVIDER_M, at + DIVIDER_M);
            paint[k] = (at - DIVIDER_M * 0.5, at + DIVIDER_M * 0.5);
        }
        let cw = track.curb_width as f32;
        Some(Self {
            half_width: hw,
            inner: hw - EDGE_LINE_M,
            inner_right: -hw + EDGE_LINE_M,
            paint,
            half_lap: p.lap * 0.5,
            lap: p.lap,
            dividers,
            count,
            curb_out: hw + cw,
            runoff_edge: hw + track.runoff as f32,
            curb_out_right: -hw - cw,
        })
    }
}

/// Eight pixels' extent on the ground: across the road (`d`) and along the lap (`s`), from
/// their four corners.
pub(super) struct Extent {
    pub d0: __m256,
    pub d1: __m256,
    pub s0: __m256,
    pub s1: __m256,
}

/// Which of eight pixels from `first` are which surface, and their extent on the ground.
pub(super) struct Classes {
    /// All four corners on the field.
    pub on: __m256,
    /// Asphalt between the lines.
    pub road: __m256,
    /// Grass between the kerbs and the run-off's end.
    pub lawn: __m256,
    /// Wholly on the road, near a line.
    pub lined: __m256,
    pub extent: Extent,
}

/// The classes of the eight pixels from `first`, by the scalar shading's own tests.
#[target_feature(enable = "avx2")]
pub(super) fn classify(
    across: &Across,
    top: &CornerRow,
    bottom: &CornerRow,
    first: usize,
) -> Classes {
    let splat = _mm256_set1_ps;
    let load = |v: &[f32], at: usize| {
        let s = &v[at..at + LANES];
        // SAFETY: `s` holds eight floats.
        unsafe { _mm256_loadu_ps(s.as_ptr()) }
    };
    let quad = [
        load(&top.d, first),
        load(&top.d, first + 1),
        load(&bottom.d, first),
        load(&bottom.d, first + 1),
    ];
    let on = _mm256_and_ps(
        _mm256_and_ps(valid(top, first), valid(top, first + 1)),
        _mm256_and_ps(valid(bottom, first), valid(bottom, first + 1)),
    );
    // A corner that is not a number is left to the scalar pass's own minimum.
    let odd = _mm256_or_ps(
        _mm256_cmp_ps::<_CMP_UNORD_Q>(quad[0], quad[1]),
        _mm256_cmp_ps::<_CMP_UNORD_Q>(quad[2], quad[3]),
    );
    let d0 = _mm256_min_ps(_mm256_min_ps(_mm256_min_ps(quad[0], quad[1]), quad[2]), quad[3]);
    let d1 = _mm256_max_ps(_mm256_max_ps(_mm256_max_ps(quad[0], quad[1]), quad[2]), quad[3]);
    let above = |v: __m256, t: f32| _mm256_cmp_ps::<_CMP_GT_OQ>(v, splat(t));
    let below = |v: __m256, t: f32| _mm256_cmp_ps::<_CMP_LT_OQ>(v, splat(t));
    let mut touches = _mm256_setzero_ps();
    for &(lo, hi) in &across.dividers[..across.count] {
        touches = _mm256_or_ps(touches, _mm256_and_ps(above(d1, lo), below(d0, hi)));
    }
    let plain = _mm256_andnot_ps(odd, on);
    let road = _mm256_andnot_ps(
        touches,
        _mm256_and_ps(plain, _mm256_and_ps(above(d0, -across.inner), below(d1, across.inner))),
    );
    let lawn = _mm256_andnot_ps(
        road,
        _mm256_and_ps(
            plain,
            _mm256_or_ps(
                _mm256_and_ps(above(d0, across.curb_out), below(d1, across.runoff_edge)),
                _mm256_and_ps(below(d1, across.curb_out_right), above(d0, -across.runoff_edge)),
            ),
        ),
    );
    // Wholly on the road but near a line: the lines over the asphalt, where the pixel's extent
    // along the lap is wider than the dashes' point-sample limit too.
    let s_quad = [
        load(&top.s, first),
        load(&top.s, first + 1),
        load(&bottom.s, first),
        load(&bottom.s, first + 1),
    ];
    let (s0, s1) = lap_extent(across, s_quad);
    let wide =
        |lo: __m256, hi: __m256| _mm256_cmp_ps::<_CMP_GE_OQ>(_mm256_sub_ps(hi, lo), splat(1e-4));
    let on_road = _mm256_and_ps(above(d0, -across.half_width), below(d1, across.half_width));
    let lined = _mm256_andnot_ps(
        _mm256_or_ps(
            road,
            _mm256_or_ps(
                _mm256_cmp_ps::<_CMP_UNORD_Q>(s_quad[0], s_quad[1]),
                _mm256_cmp_ps::<_CMP_UNORD_Q>(s_quad[2], s_quad[3]),
            ),
        ),
        _mm256_and_ps(_mm256_and_ps(plain, on_road), _mm256_and_ps(wide(d0, d1), wide(s0, s1))),
    );
    Classes { on, road, lawn, lined, extent: Extent { d0, d1, s0, s1 } }
}

/// Which of eight corners from `first` are valid, as lane masks.
#[target_feature(enable = "avx2")]
fn valid(row: &CornerRow, first: usize) -> __m256 {
    let bytes = &row.valid[first..first + LANES];
    // SAFETY: the slice holds eight bytes, each a bool (0 or 1).
    let wide = unsafe { _mm256_cvtepu8_epi32(_mm_loadl_epi64(bytes.as_ptr().cast())) };
    _mm256_castsi256_ps(_mm256_cmpgt_epi32(wide, _mm256_setzero_si256()))
}

/// The `s` range of eight pixels from their four corners' (the first corner's lap, the others
/// taken across the lap's end where they lie more than half a lap from it), as the scalar
/// shading finds it.
#[inline]
#[target_feature(enable = "avx2")]
fn lap_extent(across: &Across, quad: [__m256; 4]) -> (__m256, __m256) {
    let splat = _mm256_set1_ps;
    let base = quad[0];
    let (mut s0, mut s1) = (base, base);
    for &s in &quad[1..] {
        let ahead = _mm256_cmp_ps::<_CMP_GT_OQ>(_mm256_sub_ps(s, base), splat(across.half_lap));
        let behind = _mm256_cmp_ps::<_CMP_GT_OQ>(_mm256_sub_ps(base, s), splat(across.half_lap));
        let s = _mm256_blendv_ps(
            _mm256_blendv_ps(s, _mm256_add_ps(s, splat(across.lap)), behind),
            _mm256_sub_ps(s, splat(across.lap)),
            ahead,
        );
        s0 = _mm256_min_ps(s0, s);
        s1 = _mm256_max_ps(s1, s);
    }
    (s0, s1)
}

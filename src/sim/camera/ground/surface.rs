//! The colour of one ground pixel, in the two steps a row is painted in: its surface (road,
//! lines, kerbs, grass, run-off and lake, from the pixel's four ground corners, the textures and
//! the ground map), then the light on it, the rain and the fog. These are the scalar passes;
//! [`super::avx2`] does the common pixels of a row eight at a time with the same arithmetic.

use super::super::ground_map::GroundSample;
use super::super::light::{Look, lit};
use super::super::texture::{MipLevel, TexelPos};
use super::super::{coverage, lerp3, periodic_coverage};
use super::{Corner, CornerRow};
use crate::sim::track::Track;

pub(super) const ASPHALT: [f32; 3] = [0.36, 0.36, 0.38];
pub(super) const GRASS: [f32; 3] = [0.30, 0.52, 0.22];
pub(super) const ROUGH: [f32; 3] = [0.22, 0.40, 0.17];
const WATER: [f32; 3] = [0.20, 0.38, 0.55];
pub(super) const PAINT: [f32; 3] = [0.92, 0.92, 0.90];
const CURB_RED: [f32; 3] = [0.78, 0.12, 0.10];
const CURB_WHITE: [f32; 3] = [0.90, 0.90, 0.88];
/// A kerb with its paint worn off, and grass worn down to dry earth.
const CURB_BARE: [f32; 3] = [0.52, 0.50, 0.48];
pub(super) const BARE_EARTH: [f32; 3] = [0.46, 0.40, 0.28];

/// Edge line width (painted inside the road edge).
pub(super) const EDGE_LINE_M: f32 = 0.20;
/// Lane divider width, dash length and dash period.
pub(super) const DIVIDER_M: f32 = 0.15;
pub(super) const DASH_M: f32 = 3.0;
pub(super) const DASH_PERIOD_M: f32 = 9.0;
/// Curb stripe period (one red, one white block).
const CURB_PERIOD_M: f32 = 2.0;

/// Where a pixel's ground point falls in each texture.
#[derive(Clone, Copy)]
pub(super) struct TexAt {
    pub asphalt: TexelPos,
    pub grass: TexelPos,
}

impl TexAt {
    /// This position moved `n` steps of `step` along the row.
    #[inline]
    pub(super) fn advanced(self, step: TexAt, n: usize) -> Self {
        Self {
            asphalt: self.asphalt.advanced(step.asphalt, n),
            grass: self.grass.advanced(step.grass, n),
        }
    }
}

/// What one ground row is painted with: the texture levels for its footprint, where its first
/// pixel falls in them and the step to the next, the track, the look and the row's fog.
pub(super) struct RowPaint<'a> {
    pub asphalt: MipLevel<'a>,
    pub grass: MipLevel<'a>,
    pub at: TexAt,
    pub step: TexAt,
    pub track: &'a Track,
    pub lap: f32,
    pub look: &'a Look,
    pub fog: f32,
}

/// A row's pixels as three planes, one a channel.
#[derive(Debug, Default)]
pub(super) struct Planes(pub [Vec<f32>; 3]);

impl Planes {
    pub(super) fn resize(&mut self, n: usize) {
        for plane in &mut self.0 {
            plane.resize(n, 0.0);
        }
    }

    #[inline]
    pub(super) fn set(&mut self, u: usize, c: [f32; 3]) {
        for (plane, v) in self.0.iter_mut().zip(c) {
            plane[u] = v;
        }
    }

    #[inline]
    pub(super) fn get(&self, u: usize) -> [f32; 3] {
        [self.0[0][u], self.0[1][u], self.0[2][u]]
    }
}

/// The surface's colour of pixel `u` of the row between corner rows `top` and `bottom`.
#[inline]
pub(super) fn surface_colour(
    p: &RowPaint<'_>,
    top: &CornerRow,
    bottom: &CornerRow,
    u: usize,
    ground: &GroundSample,
) -> [f32; 3] {
    let quad = [top.get(u), top.get(u + 1), bottom.get(u), bottom.get(u + 1)];
    let at = p.at.advanced(p.step, u);
    if quad.iter().all(|c| c.valid) {
        shade_ground(p, &quad, at, ground)
    } else {
        lerp3(GRASS, ROUGH, 0.6 + 0.4 * p.grass.sample_at(at.grass))
    }
}

/// The surfaces of pixels `from..` of the row into `out`, one pixel at a time.
pub(super) fn surfaces_portable(
    p: &RowPaint<'_>,
    top: &CornerRow,
    bottom: &CornerRow,
    ground: &[GroundSample],
    from: usize,
    out: &mut Planes,
) {
    for (u, g) in ground.iter().enumerate().skip(from) {
        out.set(u, surface_colour(p, top, bottom, u, g));
    }
}

/// The light, the rain and the fog on a surface's colour `c`, with `shadow` of the sun blocked.
#[inline]
pub(super) fn lit_colour(
    p: &RowPaint<'_>,
    c: [f32; 3],
    shadow: f32,
    ground: &GroundSample,
) -> [f32; 3] {
    let look = p.look;
    let mut color = c;
    if look.lit_by_sun {
        color = lit(color, look.ground_light(shadow));
    }
    if look.world.rain > 0.0 {
        color = weather(look, color, ground);
    }
    lerp3(color, look.haze, p.fog)
}

/// Pixels `from..` of the row lit, wetted and fogged from their surfaces, into `row`;
/// `shadow[u]` is the sun blocked at pixel `u` (read only when the sun lights the ground).
pub(super) fn light_portable(
    p: &RowPaint<'_>,
    surfaces: &Planes,
    shadow: &[f32],
    ground: &[GroundSample],
    from: usize,
    row: &mut [[f32; 3]],
) {
    for (u, px) in row.iter_mut().enumerate().skip(from) {
        let s = if p.look.lit_by_sun { shadow[u] } else { 0.0 };
        *px = lit_colour(p, surfaces.get(u), s, &ground[u]);
    }
}

/// The road, lines, curbs and verge for one pixel from its four ground corners.
#[inline]
fn shade_ground(
    p: &RowPaint<'_>,
    quad: &[Corner; 4],
    at: TexAt,
    ground: &GroundSample,
) -> [f32; 3] {
    let (track, lap) = (p.track, p.lap);
    let d0 = quad[0].d.min(quad[1].d).min(quad[2].d).min(quad[3].d);
    let d1 = quad[0].d.max(quad[1].d).max(quad[2].d).max(quad[3].d);
    let hw = (track.width * 0.5) as f32;
    let lane_w = hw * 2.0 / track.lanes as f32;
    let inner = hw - EDGE_LINE_M;

    // Fast path, most pixels: plain asphalt between the lines.
    if d0 > -inner && d1 < inner {
        let touches_divider = (1..track.lanes).any(|k| {
            let at = hw - lane_w * k as f32;
            d1 > at - DIVIDER_M && d0 < at + DIVIDER_M
        });
        if !touches_divider {
            return asphalt(p, at, ground);
        }
    }
    let cw = track.curb_width as f32;
    let runoff_edge = hw + track.runoff as f32;
    // Fast path: plain grass between the curbs and the end of the run-off.
    if (d0 > hw + cw && d1 < runoff_edge) || (d1 < -hw - cw && d0 > -runoff_edge) {
        return grass(p, at, ground);
    }

    let base = quad[0].s;
    let mut s0 = base;
    let mut s1 = base;
    for c in &quad[1..] {
        let mut s = c.s;
        if s - base > lap * 0.5 {
            s -= lap;
        } else if base - s > lap * 0.5 {
            s += lap;
        }
        s0 = s0.min(s);
        s1 = s1.max(s);
    }
    let mut s_mid = 0.5 * (s0 + s1);
    if s_mid < 0.0 {
        s_mid += lap;
    }
    let d_mid = 0.5 * (d0 + d1);
    let side = if d_mid >= 0.0 { 1.0 } else { -1.0 };
    let profile = track.profile_at(f64::from(s_mid));

    let mut color = grass(p, at, ground);
    // Beyond the run-off: rough ground, or the lake.
    let beyond = if side > 0.0 {
        coverage(runoff_edge, f32::MAX, d0, d1)
    } else {
        coverage(f32::MIN, -runoff_edge, d0, d1)
    };
    if beyond > 0.0 {
        let far = if profile.side(side).water { WATER } else { ROUGH };
        color = lerp3(color, far, beyond);
    }
    let road = coverage(-hw, hw, d0, d1);
    if road > 0.0 {
        color = lerp3(color, asphalt(p, at, ground), road);
        let edge =
            coverage(hw - EDGE_LINE_M, hw, d0, d1) + coverage(-hw, -hw + EDGE_LINE_M, d0, d1);
        if edge > 0.0 {
            color = lerp3(color, PAINT, edge.min(1.0) * ground.paint);
        }
        for k in 1..track.lanes {
            let at = hw - lane_w * k as f32;
            let across = coverage(at - DIVIDER_M * 0.5, at + DIVIDER_M * 0.5, d0, d1);
            if across > 0.0 {
                let along = periodic_coverage(DASH_PERIOD_M, DASH_M, s0, s1);
                color = lerp3(color, PAINT, across * along * ground.paint);
            }
        }
    }
    for curb_side in [1.0f32, -1.0] {
        if profile.side(f64::from(curb_side)).curb {
            let cov = if curb_side > 0.0 {
                coverage(hw, hw + cw, d0, d1)
            } else {
                coverage(-hw - cw, -hw, d0, d1)
            };
            if cov > 0.0 {
                let red = periodic_coverage(CURB_PERIOD_M, CURB_PERIOD_M * 0.5, s0, s1);
                let paint = lerp3(CURB_WHITE, CURB_RED, red);
                let kerb = worn(CURB_BARE, paint, ground.paint);
                let kerb = [kerb[0] + ground.tone, kerb[1] + ground.tone, kerb[2] + ground.tone];
                color = lerp3(color, kerb, cov);
            }
        }
    }
    color
}

#[inline]
fn asphalt(p: &RowPaint<'_>, at: TexAt, ground: &GroundSample) -> [f32; 3] {
    let n = 0.07 * p.asphalt.sample_at(at.asphalt) + ground.tone;
    [ASPHALT[0] + n, ASPHALT[1] + n, ASPHALT[2] + n]
}

/// Grass, as varied as the ground map says: its tone, and how much of its green is left.
#[inline]
fn grass(p: &RowPaint<'_>, at: TexAt, ground: &GroundSample) -> [f32; 3] {
    let lawn = lerp3(GRASS, ROUGH, 0.5 + 0.5 * p.grass.sample_at(at.grass));
    let c = worn(BARE_EARTH, lawn, ground.paint);
    [c[0] + ground.tone, c[1] + ground.tone, c[2] + ground.tone]
}

/// A surface's colour with `left` of it (0 to 1) left over `bare`; exactly `fresh` when all is.
#[inline]
fn worn(bare: [f32; 3], fresh: [f32; 3], left: f32) -> [f32; 3] {
    if left >= 1.0 { fresh } else { lerp3(bare, fresh, left) }
}

/// Rain on the ground: everything darker when wet, the sky mirrored in the puddles.
#[inline]
fn weather(look: &Look, color: [f32; 3], ground: &GroundSample) -> [f32; 3] {
    let rain = look.world.rain as f32;
    let k = 1.0 - 0.3 * rain;
    let wet = [color[0] * k, color[1] * k, color[2] * k];
    if ground.puddle <= 0.0 {
        return wet;
    }
    let mirror = [look.sky_horizon[0] * 0.8, look.sky_horizon[1] * 0.8, look.sky_horizon[2] * 0.8];
    lerp3(wet, mirror, 0.7 * ground.puddle)
}

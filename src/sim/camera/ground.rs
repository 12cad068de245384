//! Sky, hills and the ground plane: road surface, lane and edge lines, curbs, grass and water.

use super::ground_map::{GroundMap, GroundSample, MapRow};
use super::light::{Look, lit};
use super::sky::SkyColumns;
use super::texture::{MipLevel, TexelPos};
use super::{Band, HEIGHT, Textures, View, WIDTH, coverage, lerp3, periodic_coverage};
use crate::sim::track::Track;

const ASPHALT: [f32; 3] = [0.36, 0.36, 0.38];
const GRASS: [f32; 3] = [0.30, 0.52, 0.22];
const ROUGH: [f32; 3] = [0.22, 0.40, 0.17];
const WATER: [f32; 3] = [0.20, 0.38, 0.55];
const PAINT: [f32; 3] = [0.92, 0.92, 0.90];
const CURB_RED: [f32; 3] = [0.78, 0.12, 0.10];
const CURB_WHITE: [f32; 3] = [0.90, 0.90, 0.88];
/// A kerb with its paint worn off, and grass worn down to dry earth.
const CURB_BARE: [f32; 3] = [0.52, 0.50, 0.48];
const BARE_EARTH: [f32; 3] = [0.46, 0.40, 0.28];

/// Edge line width (painted inside the road edge).
const EDGE_LINE_M: f32 = 0.20;
/// Lane divider width, dash length and dash period.
const DIVIDER_M: f32 = 0.15;
const DASH_M: f32 = 3.0;
const DASH_PERIOD_M: f32 = 9.0;
/// Curb stripe period (one red, one white block).
const CURB_PERIOD_M: f32 = 2.0;
/// Beyond this the ground is haze.
const FOG_M: f32 = 700.0;
/// The car's body as its shadow sees it: half length, half width, roof height, metres.
const CAR_HALF_LENGTH_M: f32 = 2.3;
const CAR_HALF_WIDTH_M: f32 = 0.95;
const CAR_ROOF_M: f32 = 1.45;
/// Rows nearer than this may show the car's shadow.
const CAR_SHADOW_RANGE_M: f32 = 18.0;

/// One pixel corner on the ground.
#[derive(Debug, Clone, Copy, Default)]
struct Corner {
    s: f32,
    d: f32,
    valid: bool,
}

/// Two rows of pixel corners, and a row's ground map readings, reused across frames.
#[derive(Debug, Default)]
pub(super) struct Scratch {
    top: Vec<Corner>,
    bottom: Vec<Corner>,
    map_row: MapRow,
    ground: Vec<GroundSample>,
}

/// Per-row shading inputs: texture levels chosen for the row's footprint.
/// Where a pixel's ground point falls in each texture.
#[derive(Clone, Copy)]
struct TexAt {
    asphalt: TexelPos,
    grass: TexelPos,
}

struct RowShade<'a> {
    asphalt: MipLevel<'a>,
    grass: MipLevel<'a>,
}

/// Fills every pixel of the band with sky, hills or ground.
pub(super) fn draw_sky_and_ground(
    tex: &Textures,
    look: &Look,
    scratch: &mut Scratch,
    track: &Track,
    view: &View,
    band: &mut Band<'_>,
) {
    let sky = SkyColumns::new(view, band.cols.clone());
    let horizon = view.horizon_row();
    let lap = track.field().lap_length();
    let cols = band.cols.clone();
    scratch.top.resize(cols.len() + 1, Corner::default());
    scratch.bottom.resize(cols.len() + 1, Corner::default());
    // Rows wholly under the hood are never seen: the hood overdraws them.
    let ground_end = band.hood_row.min(HEIGHT);
    let mut top_ok = corner_row(track, view, 0.0, cols.start, &mut scratch.top);
    for v in 0..ground_end {
        let bottom_ok = corner_row(track, view, (v + 1) as f32, cols.start, &mut scratch.bottom);
        let row = band.row(v);
        let (b_top, b_bot) = (view.b(v as f32), view.b((v + 1) as f32));
        if bottom_ok {
            let z_top = if top_ok { view.ground_z(b_top) } else { FOG_M };
            let z_bot = view.ground_z(b_bot);
            let z_mid = 0.5 * (z_top.min(FOG_M) + z_bot);
            // Ground footprint of a pixel: its width across the row, or its depth along it.
            let footprint = (z_mid / view.focal).max(z_top.min(FOG_M) - z_bot);
            let shade = RowShade {
                asphalt: tex.asphalt.level(footprint),
                grass: tex.grass.level(footprint),
            };
            let fog = look.fog(z_mid);
            let rain = look.world.rain > 0.0;
            let map = look.ground.as_deref().map(|m| (m, m.level_for(footprint)));
            let a0 = view.a(cols.start as f32 + 0.5);
            let row_x0 = view.x + view.fwd[0] * z_mid + view.right[0] * z_mid * a0;
            let row_y0 = view.y + view.fwd[1] * z_mid + view.right[1] * z_mid * a0;
            let step = z_mid / view.focal;
            let (dx, dy) = (view.right[0] * step, view.right[1] * step);
            let car_shadow = if look.shadow_depth > 0.0 && z_mid < CAR_SHADOW_RANGE_M {
                car_shadow_columns(view, look, [row_x0, row_y0], [dx, dy], cols.len())
            } else {
                0..0
            };
            let mut at = TexAt {
                asphalt: shade.asphalt.position(row_x0, row_y0),
                grass: shade.grass.position(row_x0, row_y0),
            };
            let step =
                TexAt { asphalt: shade.asphalt.step(dx, dy), grass: shade.grass.step(dx, dy) };
            if let Some((map, level)) = map {
                read_map_row(map, level, lap, scratch);
            }
            for (u, px) in row.iter_mut().enumerate() {
                let quad =
                    [scratch.top[u], scratch.top[u + 1], scratch.bottom[u], scratch.bottom[u + 1]];
                let on_field = quad[0].valid && quad[1].valid && quad[2].valid && quad[3].valid;
                let ground = if map.is_some() { scratch.ground[u] } else { GroundSample::NONE };
                let mut color = if on_field {
                    shade_ground(&shade, track, lap, &quad, at, &ground)
                } else {
                    lerp3(GRASS, ROUGH, 0.6 + 0.4 * shade.grass.sample_at(at.grass))
                };
                if look.lit_by_sun {
                    let mut shadow = ground.shadow;
                    if car_shadow.contains(&u) {
                        let x = row_x0 + dx * u as f32;
                        let y = row_y0 + dy * u as f32;
                        shadow = shadow.max(car_shadow_at(view, look, x, y));
                    }
                    color = lit(color, look.ground_light(shadow));
                }
                if rain {
                    color = weather(look, color, &ground);
                }
                *px = lerp3(color, look.haze, fog);
                at.asphalt.advance(step.asphalt);
                at.grass.advance(step.grass);
            }
            let sky_frac = (horizon - v as f32).clamp(0.0, 1.0);
            if sky_frac > 0.0 {
                let mut sky_row = [[0f32; 3]; WIDTH];
                let sky_row = &mut sky_row[..cols.len()];
                sky.fill_row(look, view, b_top, b_bot, cols.start, sky_row);
                for (px, &s) in row.iter_mut().zip(sky_row.iter()) {
                    *px = lerp3(*px, s, sky_frac);
                }
            }
        } else {
            // Entirely above the horizon, or so far out that the ground is haze.
            let ground_frac = ((v + 1) as f32 - horizon).clamp(0.0, 1.0);
            sky.fill_row(look, view, b_top, b_bot, cols.start, row);
            if ground_frac > 0.0 {
                for px in row.iter_mut() {
                    *px = lerp3(*px, look.haze, ground_frac);
                }
            }
        }
        std::mem::swap(&mut scratch.top, &mut scratch.bottom);
        top_ok = bottom_ok;
    }
}

/// Computes the `(s, d)` of the pixel corners on image row edge `v`; false when the row is at
/// or above the horizon (or beyond the fog).
/// `out[j]` is the corner at column edge `first + j`.
fn corner_row(track: &Track, view: &View, v: f32, first: usize, out: &mut [Corner]) -> bool {
    let b = view.b(v);
    if view.descent(b) <= 1e-4 {
        return false;
    }
    let z = view.ground_z(b);
    if z > FOG_M {
        return false;
    }
    let field = track.field();
    let lateral_per_a = view.height / view.descent(b);
    let (wx, wy) = (
        view.x + view.fwd[0] * z + view.right[0] * lateral_per_a * view.a(first as f32),
        view.y + view.fwd[1] * z + view.right[1] * lateral_per_a * view.a(first as f32),
    );
    let step = lateral_per_a / view.focal;
    let (dx, dy) = (view.right[0] * step, view.right[1] * step);
    // Exact lookups at even corners; odd corners interpolate their neighbours, which is exact to
    // second order because a row is a straight line on the ground and (s, d) vary smoothly
    // along it. Where the neighbours disagree (grid edge, start/finish line) look up instead.
    let lookup = |x: f32, y: f32| match field.lookup(f64::from(x), f64::from(y)) {
        Some((s, d)) => Corner { s, d, valid: true },
        None => Corner::default(),
    };
    let n = out.len();
    for j in (0..n).step_by(2) {
        out[j] = lookup(wx + dx * j as f32, wy + dy * j as f32);
    }
    for j in (1..n).step_by(2) {
        let (l, r) = (out[j - 1], out.get(j + 1).copied().unwrap_or_default());
        out[j] = if l.valid && r.valid && (l.s - r.s).abs() < 20.0 {
            Corner { s: 0.5 * (l.s + r.s), d: 0.5 * (l.d + r.d), valid: true }
        } else {
            lookup(wx + dx * j as f32, wy + dy * j as f32)
        };
    }
    true
}

/// The road, lines, curbs and verge for one pixel from its four ground corners.
#[inline]
fn shade_ground(
    shade: &RowShade<'_>,
    track: &Track,
    lap: f32,
    quad: &[Corner; 4],
    at: TexAt,
    ground: &GroundSample,
) -> [f32; 3] {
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
            return asphalt(shade, at, ground);
        }
    }
    let cw = track.curb_width as f32;
    let runoff_edge = hw + track.runoff as f32;
    // Fast path: plain grass between the curbs and the end of the run-off.
    if (d0 > hw + cw && d1 < runoff_edge) || (d1 < -hw - cw && d0 > -runoff_edge) {
        return grass(shade, at, ground);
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

    let mut color = grass(shade, at, ground);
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
        color = lerp3(color, asphalt(shade, at, ground), road);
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
fn asphalt(shade: &RowShade<'_>, at: TexAt, ground: &GroundSample) -> [f32; 3] {
    let n = 0.07 * shade.asphalt.sample_at(at.asphalt) + ground.tone;
    [ASPHALT[0] + n, ASPHALT[1] + n, ASPHALT[2] + n]
}

/// The ground map at each pixel's centre of the row between the corner rows in `scratch`
/// (from its four corners), into `scratch.ground`; nothing off the field.
fn read_map_row(map: &GroundMap, level: usize, lap: f32, scratch: &mut Scratch) {
    let n = scratch.top.len() - 1;
    let at = &mut scratch.map_row;
    at.s.clear();
    at.d.clear();
    at.on_field.clear();
    for u in 0..n {
        let quad = [scratch.top[u], scratch.top[u + 1], scratch.bottom[u], scratch.bottom[u + 1]];
        let (a, b) = (quad[0].s, quad[3].s);
        at.s.push(if (a - b).abs() < 0.5 * lap { 0.5 * (a + b) } else { a });
        at.d.push(0.25 * (quad[0].d + quad[1].d + quad[2].d + quad[3].d));
        at.on_field.push(quad.iter().all(|c| c.valid));
    }
    scratch.ground.resize(n, GroundSample::NONE);
    map.sample_row(at, level, &mut scratch.ground);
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

/// The columns of a row (its ground points `start + k * step`) that the car's shadow may
/// reach: those within a circle around the shadow's middle that holds all of it.
fn car_shadow_columns(
    view: &View,
    look: &Look,
    start: [f32; 2],
    step: [f32; 2],
    len: usize,
) -> std::ops::Range<usize> {
    let run = CAR_ROOF_M / look.tan_elevation;
    let centre =
        [view.car[0] - look.sun_h[0] * 0.55 * run, view.car[1] - look.sun_h[1] * 0.55 * run];
    let radius = CAR_HALF_LENGTH_M.hypot(CAR_HALF_WIDTH_M) + 0.35 * run + 0.3;
    let rel = [start[0] - centre[0], start[1] - centre[1]];
    let a = step[0] * step[0] + step[1] * step[1];
    let b = 2.0 * (rel[0] * step[0] + rel[1] * step[1]);
    let c = rel[0] * rel[0] + rel[1] * rel[1] - radius * radius;
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 || a <= 0.0 {
        return 0..0;
    }
    let root = disc.sqrt();
    let (lo, hi) = ((-b - root) / (2.0 * a), (-b + root) / (2.0 * a));
    (lo.max(0.0) as usize).min(len)..(hi.max(0.0).ceil() as usize + 1).min(len)
}

/// The share of the sun the car's own body blocks at ground point `(x, y)`: the points whose
/// ray towards the sun passes through the body, sampled at three heights.
#[inline]
fn car_shadow_at(view: &View, look: &Look, x: f32, y: f32) -> f32 {
    let mut blocked = 0.0f32;
    for k in [0.2f32, 0.55, 0.9] {
        let run = k * CAR_ROOF_M / look.tan_elevation;
        let px = x + look.sun_h[0] * run - view.car[0];
        let py = y + look.sun_h[1] * run - view.car[1];
        let along = (px * view.fwd[0] + py * view.fwd[1]).abs();
        let side = (px * view.right[0] + py * view.right[1]).abs();
        let inside = ((CAR_HALF_LENGTH_M - along) / 0.2 + 0.5).clamp(0.0, 1.0)
            * ((CAR_HALF_WIDTH_M - side) / 0.2 + 0.5).clamp(0.0, 1.0);
        blocked = blocked.max(inside);
    }
    blocked
}

/// Grass, as varied as the ground map says: its tone, and how much of its green is left.
#[inline]
fn grass(shade: &RowShade<'_>, at: TexAt, ground: &GroundSample) -> [f32; 3] {
    let lawn = lerp3(GRASS, ROUGH, 0.5 + 0.5 * shade.grass.sample_at(at.grass));
    let c = worn(BARE_EARTH, lawn, ground.paint);
    [c[0] + ground.tone, c[1] + ground.tone, c[2] + ground.tone]
}

/// A surface's colour with `left` of it (0 to 1) left over `bare`; exactly `fresh` when all is.
#[inline]
fn worn(bare: [f32; 3], fresh: [f32; 3], left: f32) -> [f32; 3] {
    if left >= 1.0 { fresh } else { lerp3(bare, fresh, left) }
}

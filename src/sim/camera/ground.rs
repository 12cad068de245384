//! Sky, hills and the ground plane: road surface, lane and edge lines, curbs, grass and water.

use super::texture::{MipLevel, TexelPos};
use super::{Band, HEIGHT, Textures, View, WIDTH, coverage, lerp3, periodic_coverage};
use crate::sim::track::Track;

const SKY_TOP: [f32; 3] = [0.30, 0.50, 0.82];
const SKY_HORIZON: [f32; 3] = [0.72, 0.80, 0.90];
const HAZE: [f32; 3] = [0.66, 0.72, 0.76];
const HILLS: [f32; 3] = [0.36, 0.47, 0.42];
const ASPHALT: [f32; 3] = [0.36, 0.36, 0.38];
const GRASS: [f32; 3] = [0.30, 0.52, 0.22];
const ROUGH: [f32; 3] = [0.22, 0.40, 0.17];
const WATER: [f32; 3] = [0.20, 0.38, 0.55];
const PAINT: [f32; 3] = [0.92, 0.92, 0.90];
const CURB_RED: [f32; 3] = [0.78, 0.12, 0.10];
const CURB_WHITE: [f32; 3] = [0.90, 0.90, 0.88];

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

/// One pixel corner on the ground.
#[derive(Debug, Clone, Copy, Default)]
struct Corner {
    s: f32,
    d: f32,
    valid: bool,
}

/// Two rows of pixel corners, reused across frames.
#[derive(Debug, Default)]
pub(super) struct Scratch {
    top: Vec<Corner>,
    bottom: Vec<Corner>,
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
            let fog = 1.0 - (-z_mid / 350.0).exp();
            let a0 = view.a(cols.start as f32 + 0.5);
            let row_x0 = view.x + view.fwd[0] * z_mid + view.right[0] * z_mid * a0;
            let row_y0 = view.y + view.fwd[1] * z_mid + view.right[1] * z_mid * a0;
            let step = z_mid / view.focal;
            let (dx, dy) = (view.right[0] * step, view.right[1] * step);
            let mut at = TexAt {
                asphalt: shade.asphalt.position(row_x0, row_y0),
                grass: shade.grass.position(row_x0, row_y0),
            };
            let step =
                TexAt { asphalt: shade.asphalt.step(dx, dy), grass: shade.grass.step(dx, dy) };
            for (u, px) in row.iter_mut().enumerate() {
                let quad =
                    [scratch.top[u], scratch.top[u + 1], scratch.bottom[u], scratch.bottom[u + 1]];
                let color = if quad[0].valid && quad[1].valid && quad[2].valid && quad[3].valid {
                    shade_ground(&shade, track, lap, &quad, at)
                } else {
                    lerp3(GRASS, ROUGH, 0.6 + 0.4 * shade.grass.sample_at(at.grass))
                };
                *px = lerp3(color, HAZE, fog);
                at.asphalt.advance(step.asphalt);
                at.grass.advance(step.grass);
            }
            let sky_frac = (horizon - v as f32).clamp(0.0, 1.0);
            if sky_frac > 0.0 {
                let mut sky_row = [[0f32; 3]; WIDTH];
                let sky_row = &mut sky_row[..cols.len()];
                sky.fill_row(view, b_top, b_bot, cols.start, sky_row);
                for (px, &s) in row.iter_mut().zip(sky_row.iter()) {
                    *px = lerp3(*px, s, sky_frac);
                }
            }
        } else {
            // Entirely above the horizon, or so far out that the ground is haze.
            let ground_frac = ((v + 1) as f32 - horizon).clamp(0.0, 1.0);
            sky.fill_row(view, b_top, b_bot, cols.start, row);
            if ground_frac > 0.0 {
                for px in row.iter_mut() {
                    *px = lerp3(*px, HAZE, ground_frac);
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
            return asphalt(shade, at);
        }
    }
    let cw = track.curb_width as f32;
    let runoff_edge = hw + track.runoff as f32;
    // Fast path: plain grass between the curbs and the end of the run-off.
    if (d0 > hw + cw && d1 < runoff_edge) || (d1 < -hw - cw && d0 > -runoff_edge) {
        return grass(shade, at);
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

    let mut color = grass(shade, at);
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
        color = lerp3(color, asphalt(shade, at), road);
        let edge =
            coverage(hw - EDGE_LINE_M, hw, d0, d1) + coverage(-hw, -hw + EDGE_LINE_M, d0, d1);
        if edge > 0.0 {
            color = lerp3(color, PAINT, edge.min(1.0));
        }
        for k in 1..track.lanes {
            let at = hw - lane_w * k as f32;
            let across = coverage(at - DIVIDER_M * 0.5, at + DIVIDER_M * 0.5, d0, d1);
            if across > 0.0 {
                let along = periodic_coverage(DASH_PERIOD_M, DASH_M, s0, s1);
                color = lerp3(color, PAINT, across * along);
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
                color = lerp3(color, lerp3(CURB_WHITE, CURB_RED, red), cov);
            }
        }
    }
    color
}

#[inline]
fn asphalt(shade: &RowShade<'_>, at: TexAt) -> [f32; 3] {
    let n = 0.07 * shade.asphalt.sample_at(at.asphalt);
    [ASPHALT[0] + n, ASPHALT[1] + n, ASPHALT[2] + n]
}

#[inline]
fn grass(shade: &RowShade<'_>, at: TexAt) -> [f32; 3] {
    lerp3(GRASS, ROUGH, 0.5 + 0.5 * shade.grass.sample_at(at.grass))
}

/// Per-column sky data for one frame: the hill silhouette (a fixed function of world azimuth,
/// so it turns with the car and gives a rotation cue) and the horizontal length of each column's
/// ray, which turns a row's vertical ray component into an elevation angle.
struct SkyColumns {
    hill: [f32; WIDTH],
    a2: [f32; WIDTH],
    a2_max: f32,
}

/// The hill profile's highest elevation (the sum of its amplitudes), radians.
const HILL_MAX: f32 = 0.028 + 0.012 + 0.008 + 0.004;

impl SkyColumns {
    /// The profile for columns `cols` (others stay zero).
    fn new(view: &View, cols: std::ops::Range<usize>) -> Self {
        let mut hill = [0f32; WIDTH];
        let mut a2 = [0f32; WIDTH];
        for u in cols {
            let a = view.a(u as f32 + 0.5);
            let az = view.heading - a.atan();
            hill[u] = 0.028
                + 0.012 * (3.0 * az + 1.0).sin()
                + 0.008 * (7.0 * az + 2.0).sin()
                + 0.004 * (17.0 * az).sin();
            a2[u] = a * a;
        }
        let a2_max = a2.iter().copied().fold(0.0, f32::max);
        Self { hill, a2, a2_max }
    }

    /// Sky gradient and hills for the pixels of the row between normalised rows `b_top..b_bot`.
    /// `row[k]` is column `first + k`.
    fn fill_row(&self, view: &View, b_top: f32, b_bot: f32, first: usize, row: &mut [[f32; 3]]) {
        let b_mid = 0.5 * (b_top + b_bot);
        let center_elevation = (-view.descent(b_mid)).atan2(view.cos_p - b_mid * view.sin_p);
        let sky = lerp3(SKY_HORIZON, SKY_TOP, (center_elevation / 0.6).clamp(0.0, 1.0).sqrt());
        let hills = lerp3(HILLS, HAZE, 0.35);
        let (h_top, h_bot) = (view.cos_p - b_top * view.sin_p, view.cos_p - b_bot * view.sin_p);
        let (up_top, up_bot) = (-view.descent(b_top), -view.descent(b_bot));
        // Rows wholly above the highest hill are plain sky (the widest column sees lowest).
        if up_bot / (h_bot * h_bot + self.a2_max).sqrt() > HILL_MAX {
            row.fill(sky);
            return;
        }
        for (k, px) in row.iter_mut().enumerate() {
            let u = first + k;
            // Small-angle elevation: the hills stand a few degrees above the horizon at most.
            let e_top = up_top / (h_top * h_top + self.a2[u]).sqrt();
            let e_bot = up_bot / (h_bot * h_bot + self.a2[u]).sqrt();
            let cover = coverage(f32::MIN, self.hill[u], e_bot, e_top);
            *px = if cover > 0.0 { lerp3(sky, hills, cover) } else { sky };
        }
    }
}

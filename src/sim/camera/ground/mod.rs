//! Sky, hills and the ground plane: road surface, lane and edge lines, curbs, grass and water.
//!
//! A ground row is painted in two passes, each over the whole row: the surface under each
//! pixel ([`surface`]), then the light, rain and fog on it. Between them the row's shadows are
//! gathered, the car's own added where it may fall. Where the CPU has AVX2 both passes take the
//! common pixels eight at a time ([`avx2`]), with the scalar passes' arithmetic lane by lane.

#[cfg(target_arch = "x86_64")]
mod avx2;
mod surface;

use super::ground_map::{GroundMap, GroundSample, MapRow};
use super::light::Look;
use super::sky::SkyColumns;
use super::{Band, HEIGHT, Textures, View, WIDTH, lerp3};
use crate::sim::track::Track;
use surface::{Planes, RowPaint, TexAt};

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

/// A row of pixel corners, a list per field (the vector passes read eight at once).
#[derive(Debug, Default)]
struct CornerRow {
    s: Vec<f32>,
    d: Vec<f32>,
    valid: Vec<bool>,
}

impl CornerRow {
    fn resize(&mut self, n: usize) {
        self.s.resize(n, 0.0);
        self.d.resize(n, 0.0);
        self.valid.resize(n, false);
    }

    fn len(&self) -> usize {
        self.s.len()
    }

    #[inline]
    fn get(&self, j: usize) -> Corner {
        Corner { s: self.s[j], d: self.d[j], valid: self.valid[j] }
    }

    #[inline]
    fn set(&mut self, j: usize, c: Corner) {
        (self.s[j], self.d[j], self.valid[j]) = (c.s, c.d, c.valid);
    }
}

/// Two rows of pixel corners, a row's ground map readings, shadows and surfaces, reused
/// across frames.
#[derive(Debug, Default)]
pub(super) struct Scratch {
    top: CornerRow,
    bottom: CornerRow,
    map_row: MapRow,
    ground: Vec<GroundSample>,
    shadow: Vec<f32>,
    surfaces: Planes,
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
    scratch.top.resize(cols.len() + 1);
    scratch.bottom.resize(cols.len() + 1);
    // Rows wholly under the hood are never seen: the hood overdraws them.
    let ground_end = band.hood_row.min(HEIGHT);
    let mut top_ok = corner_row(track, view, 0.0, cols.start, &mut scratch.top);
    for v in 0..ground_end {
        let bottom_ok = corner_row(track, view, (v + 1) as f32, cols.start, &mut scratch.bottom);
        let row = band.row(v);
        let (b_top, b_bot) = (view.b(v as f32), view.b((v + 1) as f32));
        if bottom_ok {
            if !top_ok {
                // The row's top edge is above the horizon or beyond the fog: the ground it shows
                // starts where the fog does.
                let b_fog = view.b_at_ground_z(FOG_M);
                corners_at(track, view, b_fog, FOG_M, cols.start, &mut scratch.top);
            }
            let z_top = if top_ok { view.ground_z(b_top) } else { FOG_M };
            let z_bot = view.ground_z(b_bot);
            let z_mid = 0.5 * (z_top.min(FOG_M) + z_bot);
            // Ground footprint of a pixel: its width across the row, or its depth along it.
            let footprint = (z_mid / view.focal).max(z_top.min(FOG_M) - z_bot);
            let (asphalt, grass) = (tex.asphalt.level(footprint), tex.grass.level(footprint));
            let a0 = view.a(cols.start as f32 + 0.5);
            let row_x0 = view.x + view.fwd[0] * z_mid + view.right[0] * z_mid * a0;
            let row_y0 = view.y + view.fwd[1] * z_mid + view.right[1] * z_mid * a0;
            let step = z_mid / view.focal;
            let (dx, dy) = (view.right[0] * step, view.right[1] * step);
            let paint = RowPaint {
                at: TexAt {
                    asphalt: asphalt.position(row_x0, row_y0),
                    grass: grass.position(row_x0, row_y0),
                },
                step: TexAt { asphalt: asphalt.step(dx, dy), grass: grass.step(dx, dy) },
                asphalt,
                grass,
                track,
                lap,
                look,
                fog: look.fog(z_mid),
            };
            if let Some(map) = look.ground.as_deref() {
                read_map_row(map, map.level_for(footprint), lap, scratch);
            } else {
                scratch.ground.clear();
                scratch.ground.resize(cols.len(), GroundSample::NONE);
            }
            if look.lit_by_sun {
                scratch.shadow.clear();
                scratch.shadow.extend(scratch.ground.iter().map(|g| g.shadow));
                if look.shadow_depth > 0.0 && z_mid < CAR_SHADOW_RANGE_M {
                    let (start, step) = ([row_x0, row_y0], [dx, dy]);
                    for u in car_shadow_columns(view, look, start, step, cols.len()) {
                        let x = row_x0 + dx * u as f32;
                        let y = row_y0 + dy * u as f32;
                        scratch.shadow[u] = scratch.shadow[u].max(car_shadow_at(view, look, x, y));
                    }
                }
            }
            paint_ground_row(&paint, scratch, row);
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

/// The ground row between the corner rows in `scratch` (its map readings and shadows read):
/// its surfaces, then the light on them, eight pixels at a time where the CPU allows.
fn paint_ground_row(paint: &RowPaint<'_>, scratch: &mut Scratch, row: &mut [[f32; 3]]) {
    let Scratch { top, bottom, ground, shadow, surfaces, .. } = scratch;
    surfaces.resize(row.len());
    #[cfg(target_arch = "x86_64")]
    let done = avx2::surfaces(paint, top, bottom, ground, surfaces);
    #[cfg(not(target_arch = "x86_64"))]
    let done = 0;
    surface::surfaces_portable(paint, top, bottom, ground, done, surfaces);
    #[cfg(target_arch = "x86_64")]
    let done = avx2::light(paint, surfaces, shadow, ground, row);
    surface::light_portable(paint, surfaces, shadow, ground, done, row);
}

/// Computes the `(s, d)` of the pixel corners on image row edge `v`; false when the row is at
/// or above the horizon (or beyond the fog).
/// `out`'s corner `j` is the corner at column edge `first + j`.
fn corner_row(track: &Track, view: &View, v: f32, first: usize, out: &mut CornerRow) -> bool {
    let b = view.b(v);
    if view.descent(b) <= 1e-4 {
        return false;
    }
    let z = view.ground_z(b);
    if z > FOG_M {
        return false;
    }
    corners_at(track, view, b, z, first, out);
    true
}

/// The `(s, d)` of the pixel corners where the ray of row coordinate `b` meets the ground `z`
/// ahead; `out`'s corner `j` is the corner at column edge `first + j`.
fn corners_at(track: &Track, view: &View, b: f32, z: f32, first: usize, out: &mut CornerRow) {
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
        out.set(j, lookup(wx + dx * j as f32, wy + dy * j as f32));
    }
    for j in (1..n).step_by(2) {
        let l = out.get(j - 1);
        let r = if j + 1 < n { out.get(j + 1) } else { Corner::default() };
        let c = if l.valid && r.valid && (l.s - r.s).abs() < 20.0 {
            Corner { s: 0.5 * (l.s + r.s), d: 0.5 * (l.d + r.d), valid: true }
        } else {
            lookup(wx + dx * j as f32, wy + dy * j as f32)
        };
        out.set(j, c);
    }
}

/// The ground map at each pixel's centre of the row between the corner rows in `scratch`
/// (from its four corners), into `scratch.ground`; nothing off the field.
fn read_map_row(map: &GroundMap, level: usize, lap: f32, scratch: &mut Scratch) {
    let n = scratch.top.len() - 1;
    let (top, bottom) = (&scratch.top, &scratch.bottom);
    let at = &mut scratch.map_row;
    at.s.resize(n, 0.0);
    at.d.resize(n, 0.0);
    at.on_field.resize(n, false);
    // Slices of one length, so that the loop has no bounds checks and the compiler vectorises.
    let (s, d, on_field) = (&mut at.s[..n], &mut at.d[..n], &mut at.on_field[..n]);
    let (top_s, bottom_s) = (&top.s[..n], &bottom.s[1..=n]);
    let [td0, td1, bd0, bd1] = [&top.d[..n], &top.d[1..=n], &bottom.d[..n], &bottom.d[1..=n]];
    let [tv0, tv1, bv0, bv1] =
        [&top.valid[..n], &top.valid[1..=n], &bottom.valid[..n], &bottom.valid[1..=n]];
    for u in 0..n {
        let (a, b) = (top_s[u], bottom_s[u]);
        s[u] = if (a - b).abs() < 0.5 * lap { 0.5 * (a + b) } else { a };
        d[u] = 0.25 * (td0[u] + td1[u] + bd0[u] + bd1[u]);
        on_field[u] = tv0[u] & tv1[u] & bv0[u] & bv1[u];
    }
    scratch.ground.resize(n, GroundSample::NONE);
    map.sample_row(at, level, &mut scratch.ground);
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

#[cfg(all(test, target_arch = "x86_64"))]
mod tests;

//! Everything that stands up from the ground: walls (traced per column), roadside objects
//! (sprites with box-filtered edges, drawn far to near) and the car's hood.

use super::light::{Look, lit};
use super::{Band, CameraSpec, HEIGHT, View, WIDTH, cover_with, coverage, lerp3};
use crate::sim::track::{ObjectKind, Track};

const WALL: [f32; 3] = [0.78, 0.78, 0.76];
const WALL_SEAM: [f32; 3] = [0.55, 0.55, 0.54];
const WALL_STRIPE: [f32; 3] = [0.85, 0.20, 0.15];
const TRUNK: [f32; 3] = [0.33, 0.24, 0.15];
const LEAVES: [f32; 3] = [0.12, 0.33, 0.14];
const POST: [f32; 3] = [0.45, 0.45, 0.45];
const HOOD: [f32; 3] = [0.16, 0.18, 0.22];

/// Walls are traced this far.
const WALL_RANGE_M: f32 = 450.0;
/// Objects are drawn this far.
const OBJECT_RANGE_M: f32 = 320.0;

/// Where a column's ground ray meets a wall face.
#[derive(Debug, Clone, Copy)]
pub(super) struct WallHit {
    /// Horizontal distance from the camera.
    pub t: f32,
    /// Lap position of the hit.
    pub s: f32,
    /// The side of the road the wall stands on (+1 left, -1 right).
    pub side: f32,
}

impl WallHit {
    /// No wall in the column.
    pub const NONE: Self = Self { t: f32::INFINITY, s: 0.0, side: 1.0 };
}

/// Traces the ground rays of columns `first..first + hits.len()` to the first wall face;
/// `INFINITY` where there is none.
pub(super) fn trace_walls(track: &Track, view: &View, first: usize, hits: &mut [WallHit]) {
    hits.fill(WallHit::NONE);
    if track.walls.is_empty() {
        return;
    }
    let field = track.field();
    // Outside the lookup grid a ray is at least this far from any wall face.
    let far_step = (crate::sim::track::field::FIELD_BAND_M as f32
        - track.walls.iter().map(|w| w.offset as f32).fold(0.0, f32::max))
    .max(2.0);
    for (k, slot) in hits.iter_mut().enumerate() {
        let a = view.a((first + k) as f32 + 0.5);
        let norm = (1.0 + a * a).sqrt();
        let dir =
            [(view.fwd[0] + view.right[0] * a) / norm, (view.fwd[1] + view.right[1] * a) / norm];
        // Sphere tracing: |d| changes at most 1 m per metre travelled, so the gap to the wall
        // face is a safe step. Capped so a wall starting just ahead is not stepped over; at
        // least 0.4 m and 2% of the distance so rays grazing a wall finish (the error is then
        // along the wall, a fraction of a pixel on screen).
        let mut t = 0.0f32;
        let mut hit = None;
        for _ in 0..160 {
            if t > WALL_RANGE_M {
                break;
            }
            let px = view.x + dir[0] * t;
            let py = view.y + dir[1] * t;
            let Some((s, d)) = field.lookup(f64::from(px), f64::from(py)) else {
                t += far_step;
                continue;
            };
            let profile = track.profile_at(f64::from(s));
            let mut gap = f32::INFINITY;
            for side in [1.0f32, -1.0] {
                if let Some(offset) = profile.side(f64::from(side)).wall {
                    let g = offset - side * d;
                    if g <= 0.02 && g > -1.0 {
                        hit = Some((t, s, side));
                    }
                    gap = gap.min(g.abs());
                }
            }
            if hit.is_some() {
                break;
            }
            t += gap.clamp(0.4, 5.0).max(t * 0.02);
        }
        if let Some((t, s, side)) = hit {
            *slot = WallHit { t, s, side };
        }
    }
}

/// Paints the walls found by [`trace_walls`] into the band.
/// `hits[k]` belongs to column `band.cols.start + k`.
pub(super) fn paint_walls(
    track: &Track,
    look: &Look,
    view: &View,
    hits: &[WallHit],
    band: &mut Band<'_>,
) {
    let first = band.cols.start;
    for (k, hit) in hits.iter().enumerate() {
        if !hit.t.is_finite() {
            continue;
        }
        let u = first + k;
        let (t_wall, s_wall) = (hit.t, hit.s);
        let a = view.a(u as f32 + 0.5);
        let height = super::wear::wall_height(track, f64::from(s_wall));
        let fog = look.fog(t_wall);
        // The face looks back at the road: its normal points away from the wall's side.
        let light = look.lit_by_sun.then(|| {
            let heading = track.line.heading_at(f64::from(s_wall)) as f32;
            look.face_light([hit.side * heading.sin(), -hit.side * heading.cos()])
        });
        // Ray height at the wall for a row edge: camera height minus the descent over distance.
        let z_at = |b: f32| {
            let horizontal = ((view.cos_p - b * view.sin_p).powi(2) + a * a).sqrt();
            view.height - t_wall * view.descent(b) / horizontal
        };
        let seam =
            coverage(0.0, 0.25, (s_wall % 4.0) - 0.02 * t_wall, (s_wall % 4.0) + 0.02 * t_wall);
        let base = lerp3(WALL, WALL_SEAM, seam * 0.6);
        // Only the rows between the wall's projected top and foot can show it.
        let along = t_wall / (1.0 + a * a).sqrt();
        let (hx, hy) = (
            view.x + (view.fwd[0] + view.right[0] * a) * along,
            view.y + (view.fwd[1] + view.right[1] * a) * along,
        );
        let foot = view.project(hx, hy, 0.0).map_or(HEIGHT as f32, |p| p.1);
        let top = view.project(hx, hy, height).map_or(0.0, |p| p.1);
        let top_row = (top.max(0.0) as usize).saturating_sub(1);
        let foot_row = ((foot.max(0.0) as usize) + 2).min(HEIGHT);
        for v in top_row..foot_row {
            let z_top = z_at(view.b(v as f32));
            let z_bot = z_at(view.b((v + 1) as f32));
            let cover = coverage(0.0, height, z_bot, z_top);
            if cover <= 0.0 {
                continue;
            }
            let stripe = coverage(height - 0.18, height, z_bot, z_top) / cover.max(1e-6);
            let mut color = lerp3(base, WALL_STRIPE, stripe.min(1.0));
            if let Some(light) = light {
                color = lit(color, light);
            }
            let color = lerp3(color, look.haze, fog);
            let px = band.px(v, u);
            *px = cover_with(*px, color, cover);
        }
    }
}

/// The objects in view, far to near.
pub(super) fn visible_objects(track: &Track, view: &View) -> Vec<usize> {
    let mut visible: Vec<(f32, usize)> = Vec::new();
    for (i, o) in track.objects.iter().enumerate() {
        let dx = o.position[0] as f32 - view.x;
        let dy = o.position[1] as f32 - view.y;
        let ahead = dx * view.fwd[0] + dy * view.fwd[1];
        if !(1.0..=OBJECT_RANGE_M).contains(&ahead) {
            continue;
        }
        let side = dx * view.right[0] + dy * view.right[1];
        if side.abs() > ahead * 1.4 + o.size[0] as f32 {
            continue;
        }
        visible.push((ahead, i));
    }
    visible.sort_by(|a, b| b.0.total_cmp(&a.0));
    visible.into_iter().map(|(_, i)| i).collect()
}

/// Draws trees, billboards and distance boards (the `visible` ones, far to near) into the band,
/// hidden behind nearer walls.
pub(super) fn draw_objects(
    track: &Track,
    look: &Look,
    view: &View,
    visible: &[usize],
    walls: &[WallHit],
    band: &mut Band<'_>,
) {
    let mut ctx = BoxCtx { view, walls, band };
    // Roadside objects face the camera: their light is that of a face turned towards it.
    let light = look.lit_by_sun.then(|| look.face_light([-view.fwd[0], -view.fwd[1]]));
    let haze = look.haze;
    let shade = |c: [f32; 3], fog: f32| {
        let c = light.map_or(c, |l| lit(c, l));
        lerp3(c, haze, fog)
    };
    for &i in visible {
        let o = &track.objects[i];
        let (ox, oy) = (o.position[0] as f32, o.position[1] as f32);
        let (w, h) = (o.size[0] as f32, o.size[1] as f32);
        let distance = (ox - view.x).hypot(oy - view.y);
        let fog = look.fog(distance);
        let tint = o.tint as f32;
        match o.kind {
            ObjectKind::Tree => {
                let leaves = lerp3(LEAVES, [0.20, 0.40, 0.16], tint);
                draw_box(&mut ctx, ox, oy, 0.35, 0.0, h * 0.3, shade(TRUNK, fog), distance);
                // A conifer: stacked tiers narrowing upwards.
                for tier in 0..4 {
                    let t0 = tier as f32 / 4.0;
                    let width = w * (1.0 - 0.8 * t0);
                    let z0 = h * (0.25 + 0.75 * t0);
                    draw_box(
                        &mut ctx,
                        ox,
                        oy,
                        width,
                        z0,
                        z0 + h * 0.22,
                        shade(leaves, fog),
                        distance,
                    );
                }
            }
            ObjectKind::Billboard => {
                let panel = lerp3([0.85, 0.75, 0.20], [0.20, 0.45, 0.80], tint);
                for post in [-0.35f32, 0.35] {
                    let (px, py) = (ox + view.right[0] * post * w, oy + view.right[1] * post * w);
                    draw_box(&mut ctx, px, py, 0.25, 0.0, h * 0.45, shade(POST, fog), distance);
                }
                draw_box(&mut ctx, ox, oy, w, h * 0.45, h, shade(panel, fog), distance);
                draw_box(
                    &mut ctx,
                    ox,
                    oy,
                    w * 0.8,
                    h * 0.62,
                    h * 0.8,
                    shade([0.95, 0.95, 0.95], fog),
                    distance,
                );
            }
            ObjectKind::Marker => {
                draw_box(&mut ctx, ox, oy, 0.12, 0.0, h * 0.5, shade(POST, fog), distance);
                draw_box(&mut ctx, ox, oy, w, h * 0.5, h, shade([0.95, 0.95, 0.95], fog), distance);
                draw_box(
                    &mut ctx,
                    ox,
                    oy,
                    w,
                    h * 0.68,
                    h * 0.82,
                    shade([0.1, 0.1, 0.1], fog),
                    distance,
                );
            }
        }
    }
}

/// Draws a camera-facing rectangle `width` wide from height `z0` to `z1` above the world point,
/// with box-filtered edges, behind any wall nearer than `distance`.
#[expect(
    clippy::too_many_arguments,
    reason = "a box is a point, a size, a height range, a colour and a depth: the call reads as the shape"
)]
fn draw_box(
    ctx: &mut BoxCtx<'_, '_, '_>,
    x: f32,
    y: f32,
    width: f32,
    z0: f32,
    z1: f32,
    color: [f32; 3],
    distance: f32,
) {
    let view = ctx.view;
    let Some((u, v_bottom, depth)) = view.project(x, y, z0) else { return };
    let Some((_, v_top, _)) = view.project(x, y, z1) else { return };
    let half = 0.5 * width * view.focal / depth;
    let (u0, u1) = (u - half, u + half);
    let cols = ctx.band.cols.clone();
    let col_lo = (u0.floor().max(0.0) as usize).max(cols.start);
    let col_hi = ((u1.ceil().min(WIDTH as f32)) as usize).min(cols.end);
    let row_lo = v_top.floor().max(0.0) as usize;
    let row_hi = (v_bottom.ceil().min(HEIGHT as f32)) as usize;
    for col in col_lo..col_hi {
        if ctx.walls[col - cols.start].t < distance {
            continue;
        }
        let cx = coverage(u0, u1, col as f32, col as f32 + 1.0);
        for row in row_lo..row_hi {
            let cy = coverage(v_top, v_bottom, row as f32, row as f32 + 1.0);
            let px = ctx.band.px(row, col);
            *px = lerp3(*px, color, cx * cy);
        }
    }
}

/// What a sprite needs to draw itself into a band.
struct BoxCtx<'v, 'w, 'b> {
    view: &'v View,
    walls: &'w [WallHit],
    band: &'w mut Band<'b>,
}

/// Where the hood's top edge crosses column `u` (an image row, fractional): a curve, shifted
/// for the side cameras.
pub(super) fn hood_edge(spec: &CameraSpec, u: usize) -> (f32, f32) {
    let shift = (spec.right_m * 60.0) as f32;
    let x = (u as f32 + 0.5 - WIDTH as f32 / 2.0 + shift) / (WIDTH as f32 / 2.0);
    (141.0 + 9.0 * x * x, x)
}

/// The first image row that the hood covers wholly in every column of `cols`.
pub(super) fn hood_full_row(spec: &CameraSpec, cols: std::ops::Range<usize>) -> usize {
    cols.map(|u| hood_edge(spec, u).0.ceil() as usize).max().unwrap_or(HEIGHT)
}

/// The car's hood along the bottom of the image, curved, seen from where the camera sits.
pub(super) fn draw_hood(spec: &CameraSpec, look: &Look, band: &mut Band<'_>) {
    let light = look.lit_by_sun.then(|| look.ground_light(0.0));
    for u in band.cols.clone() {
        let (edge, x) = hood_edge(spec, u);
        for v in (edge.floor() as usize).min(HEIGHT)..HEIGHT {
            let cover = coverage(edge, f32::MAX, v as f32, v as f32 + 1.0);
            let shade = 1.0 - 0.25 * ((v as f32 - edge) / 20.0).clamp(0.0, 1.0)
                + 0.15 * (1.0 - x.abs()).max(0.0);
            let mut color = [HOOD[0] * shade, HOOD[1] * shade, HOOD[2] * shade];
            if let Some(light) = light {
                color = lit(color, light);
            }
            let px = band.px(v, u);
            *px = cover_with(*px, color, cover);
        }
    }
}

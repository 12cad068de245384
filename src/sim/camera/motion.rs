//! The frame's motion, applied to the finished image: the body's roll (the world turned about
//! the optical axis while the hood, which rolls with the camera, holds still) and motion blur
//! (each pixel smeared along the way the ground flows past it while the shutter is open).
//!
//! Both resample the painted image rather than join the painting, because the painters work a
//! row at a time on the ground (a pixel row is a line across the road at one depth), which a
//! rolled camera no longer has. For a pinhole camera a roll about its axis is an exact rotation
//! of the image, so only the corners are lost (they take the nearest edge). The blur takes each
//! row's depth from the ground, which is right for the road and the verge and close for what
//! stands on them; the sky, at no depth, stays sharp.

use super::lens::Moment;
use super::light::Look;
use super::scene::hood_edge;
use super::view::View;
use super::{CameraSpec, HEIGHT, WIDTH};

/// At most this many samples along one pixel's smear.
const MAX_SAMPLES: usize = 8;
/// Rolls smaller than this (radians) move no corner by a tenth of a pixel: not worth a pass.
const MIN_ROLL_RAD: f32 = 5e-4;

/// What the motion does to one frame.
#[derive(Debug, Clone)]
pub(super) struct Motion {
    /// The turn of the image's content, counter-clockwise on screen.
    sin: f32,
    cos: f32,
    rolled: bool,
    /// The point the ground flows away from (where the car is heading, on the horizon).
    focus: [f32; 2],
    /// Per row: how far the ground there moves while the shutter is open, as a share of its
    /// distance from `focus` (the car's travel over the row's depth).
    flow: [f32; HEIGHT],
    blurred: bool,
    /// Per column: the row where the hood's top edge crosses it.
    hood: [f32; WIDTH],
    /// Per column: the lowest sample row that stays clear of the hood (two rows above it).
    lowest: [f32; WIDTH],
}

impl Motion {
    /// The motion of one frame, or none when it would move nothing.
    pub(super) fn new(look: &Look, view: &View, spec: &CameraSpec, moment: Moment) -> Option<Self> {
        if look.plain {
            return None;
        }
        let roll = roll_deg(look, moment).to_radians() as f32;
        let rolled = roll.abs() > MIN_ROLL_RAD;
        let travel = (moment.speed_mps * look.world.shutter_ms * 1e-3) as f32;
        let focus = [view.cx, view.horizon_row()];
        let mut flow = [0f32; HEIGHT];
        let mut blurred = false;
        if travel > 0.0 {
            let widest = (WIDTH as f32 / 2.0).hypot(HEIGHT as f32);
            for (v, share) in flow.iter_mut().enumerate() {
                let b = view.b(v as f32 + 0.5);
                if view.descent(b) > 1e-3 {
                    *share = (travel / view.ground_z(b).max(0.5)).min(0.25);
                    blurred |= *share * widest > 0.5;
                }
            }
        }
        if !rolled && !blurred {
            return None;
        }
        let (sin, cos) = roll.sin_cos();
        let hood: [f32; WIDTH] = std::array::from_fn(|u| hood_edge(spec, u).0);
        Some(Self {
            sin,
            cos,
            rolled,
            focus,
            flow,
            blurred,
            hood,
            lowest: hood.map(|edge| (edge - 2.0).max(0.0)),
        })
    }

    /// Moves the frame `rgb` (RGB8), using `source` as scratch.
    pub(super) fn apply(&self, rgb: &mut [u8], source: &mut Vec<[f32; 3]>) {
        // The painted frame in floats once, rather than each byte again at every sample.
        source.clear();
        source.extend(
            rgb.chunks_exact(3).map(|c| [f32::from(c[0]), f32::from(c[1]), f32::from(c[2])]),
        );
        let src = source.as_slice();
        let row = |(v, out): (usize, &mut [u8])| self.row(src, v, out);
        if crate::threads::cores() < 2 {
            rgb.chunks_exact_mut(WIDTH * 3).enumerate().for_each(row);
        } else {
            use rayon::prelude::*;
            rgb.par_chunks_exact_mut(WIDTH * 3).enumerate().for_each(row);
        }
    }

    /// Row `v` of the moved frame.
    fn row(&self, src: &[[f32; 3]], v: usize, out: &mut [u8]) {
        let (cx, cy) = (WIDTH as f32 / 2.0, HEIGHT as f32 / 2.0);
        let y = v as f32 + 0.5 - cy;
        for (u, px) in out.chunks_exact_mut(3).enumerate() {
            // The hood, its edge included, rolls with the camera: it stays where it is.
            if v as f32 + 1.0 > self.hood[u] {
                continue;
            }
            let x = u as f32 + 0.5 - cx;
            // Where this pixel's light enters the camera before the roll.
            let (sx, sy) = if self.rolled {
                (x * self.cos - y * self.sin + cx, x * self.sin + y * self.cos + cy)
            } else {
                (u as f32 + 0.5, v as f32 + 0.5)
            };
            let share =
                if self.blurred { self.flow[(sy.max(0.0) as usize).min(HEIGHT - 1)] } else { 0.0 };
            let d = [(sx - self.focus[0]) * share, (sy - self.focus[1]) * share];
            let samples = (d[0].hypot(d[1]).ceil() as usize).clamp(1, MAX_SAMPLES);
            if samples == 1 && !self.rolled {
                continue;
            }
            // The light that reached this pixel while the shutter was open came from nearer the
            // focus at first: sample back along the flow.
            let mut sum = [0f32; 3];
            for i in 0..samples {
                let t = i as f32 / samples as f32;
                let c = self.sample(src, sx - d[0] * t, sy - d[1] * t);
                for k in 0..3 {
                    sum[k] += c[k];
                }
            }
            let scale = 1.0 / samples as f32;
            for k in 0..3 {
                px[k] = (sum[k] * scale + 0.5) as u8;
            }
        }
    }

    /// The painted image at `(x, y)` (pixel centres at halves), bilinear, kept off the hood.
    #[inline]
    fn sample(&self, src: &[[f32; 3]], x: f32, y: f32) -> [f32; 3] {
        let x = (x - 0.5).clamp(0.0, (WIDTH - 1) as f32);
        let column = ((x + 0.5) as usize).min(WIDTH - 1);
        let y = (y - 0.5).clamp(0.0, self.lowest[column]);
        let (x0, y0) = (x as usize, y as usize);
        let (x1, y1) = ((x0 + 1).min(WIDTH - 1), (y0 + 1).min(HEIGHT - 1));
        let (fx, fy) = (x - x0 as f32, y - y0 as f32);
        let at = |u: usize, v: usize| src[v * WIDTH + u];
        let (a, b, c, e) = (at(x0, y0), at(x1, y0), at(x0, y1), at(x1, y1));
        std::array::from_fn(|k| {
            let top = a[k] + (b[k] - a[k]) * fx;
            let bottom = c[k] + (e[k] - c[k]) * fx;
            top + (bottom - top) * fy
        })
    }
}

/// The body's roll at `moment`, degrees, positive with the right side down: outwards in a
/// turn, in proportion to the cornering, and a quarter of the amplitude from the road at speed.
fn roll_deg(look: &Look, moment: Moment) -> f64 {
    let amplitude = look.world.suspension_roll_deg;
    if amplitude <= 0.0 {
        return 0.0;
    }
    let tau = std::f64::consts::TAU;
    let phase = (look.layout_seed % 997) as f64 / 997.0 * tau;
    let t = moment.t_s;
    let cornering = (moment.lateral_mps2 / 9.81).clamp(-1.2, 1.2);
    let at_speed = (moment.speed_mps / 25.0).clamp(0.0, 1.0);
    let road = 0.7 * (tau * 1.1 * t + phase).sin() + 0.3 * (tau * 2.9 * t + 3.0 * phase).sin();
    amplitude * (cornering + 0.25 * at_speed * road)
}

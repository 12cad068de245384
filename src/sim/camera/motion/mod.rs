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

#[cfg(target_arch = "x86_64")]
mod avx2;

use super::lanes::{Lanes, truncate};
use super::lens::Moment;
use super::light::Look;
use super::scene::hood_edge;
use super::view::View;
use super::{CameraSpec, HEIGHT, WIDTH};

/// A painted pixel (RGB8) as the texel the pass samples: the frame is read in floats, rather
/// than each byte again at every sample. The painters make these as they write the bytes.
#[inline]
pub(super) fn texel(rgb: &[u8]) -> Texel {
    Lanes::rgb(f32::from(rgb[0]), f32::from(rgb[1]), f32::from(rgb[2]))
}

/// A row's pixels, each moved, in place: one implementation of [`Motion::row`]'s contract.
type RowPass = fn(&Motion, &[Texel; WIDTH * HEIGHT], usize, &mut [u8]);

/// At most this many samples along one pixel's smear.
const MAX_SAMPLES: usize = 8;
/// Rolls smaller than this (radians) move no corner by a tenth of a pixel: not worth a pass.
const MIN_ROLL_RAD: f32 = 5e-4;

/// A painted pixel in floats, in four lanes so that a sample's arithmetic on its three channels
/// is one vector operation (the fourth lane carries zeros through).
pub(super) type Texel = Lanes;

/// `STEPS[n][i]`: how far back along the smear sample `i` of `n` lies, `i / n`. A table, since a
/// division per sample costs more than the rest of the sample's position.
const STEPS: [[f32; MAX_SAMPLES]; MAX_SAMPLES + 1] = {
    let mut steps = [[0.0; MAX_SAMPLES]; MAX_SAMPLES + 1];
    let mut n = 1;
    while n <= MAX_SAMPLES {
        let mut i = 0;
        while i < n {
            steps[n][i] = i as f32 / n as f32;
            i += 1;
        }
        n += 1;
    }
    steps
};

/// What the motion does to one frame.
#[derive(Debug, Clone)]
pub(super) struct Motion {
    /// The turn of the image's content, counter-clockwise on screen.
    sin: f32,
    cos: f32,
    rolled: bool,
    /// Per column: its offset from the image's centre times `cos` (`turned[0]`) and times `sin`
    /// (`turned[1]`), the column's half of the turn; a row per factor, so that the vector pass
    /// loads eight columns' at once.
    turned: [[f32; WIDTH]; 2],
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
    /// The least of `lowest`: a sample above it is clear of the hood in every column.
    lowest_anywhere: f32,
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
        let hood = std::array::from_fn(|u| hood_edge(spec, u).0);
        Some(Self::with(roll, focus, &flow, blurred, &hood))
    }

    /// The motion of a roll by `roll` radians and a flow of `flow` away from `focus` (blurring
    /// when `blurred`), above the hood edge `hood`: what the rest is derived from.
    fn with(
        roll: f32,
        focus: [f32; 2],
        flow: &[f32; HEIGHT],
        blurred: bool,
        hood: &[f32; WIDTH],
    ) -> Self {
        let (sin, cos) = roll.sin_cos();
        let lowest = hood.map(|edge| (edge - 2.0).max(0.0));
        let x = |u: usize| u as f32 + 0.5 - WIDTH as f32 / 2.0;
        let turned = [std::array::from_fn(|u| x(u) * cos), std::array::from_fn(|u| x(u) * sin)];
        Self {
            sin,
            cos,
            rolled: roll.abs() > MIN_ROLL_RAD,
            turned,
            focus,
            flow: *flow,
            blurred,
            hood: *hood,
            lowest,
            lowest_anywhere: lowest.iter().copied().fold(f32::INFINITY, f32::min),
        }
    }

    /// Moves the frame `rgb` (RGB8) whose pixels `painted` holds as texels (see [`texel`]).
    ///
    /// # Panics
    /// If `painted` is not `WIDTH * HEIGHT` texels or `rgb` not their bytes.
    pub(super) fn apply(&self, rgb: &mut [u8], painted: &[Texel]) {
        self.apply_rows(rgb, painted, Self::row);
    }

    /// [`Self::apply`] with the rows moved by `pass`.
    fn apply_rows(&self, rgb: &mut [u8], painted: &[Texel], pass: RowPass) {
        assert_eq!(rgb.len(), WIDTH * HEIGHT * 3, "a frame is WIDTH x HEIGHT RGB pixels");
        let src: &[Texel; WIDTH * HEIGHT] =
            painted.try_into().expect("a frame is WIDTH x HEIGHT pixels");
        let row = |(v, out): (usize, &mut [u8])| pass(self, src, v, out);
        if crate::threads::cores() < 2 {
            rgb.chunks_exact_mut(WIDTH * 3).enumerate().for_each(row);
        } else {
            use rayon::prelude::*;
            rgb.par_chunks_exact_mut(WIDTH * 3).enumerate().for_each(row);
        }
    }

    /// Row `v` of the moved frame: eight pixels at a time where the CPU has AVX2, else one.
    fn row(&self, src: &[Texel; WIDTH * HEIGHT], v: usize, out: &mut [u8]) {
        #[cfg(target_arch = "x86_64")]
        if avx2::row(self, src, v, out) {
            return;
        }
        self.row_portable(src, v, out);
    }

    /// Row `v` of the moved frame, a pixel at a time.
    fn row_portable(&self, src: &[Texel; WIDTH * HEIGHT], v: usize, out: &mut [u8]) {
        let (cx, cy) = (WIDTH as f32 / 2.0, HEIGHT as f32 / 2.0);
        let y = v as f32 + 0.5 - cy;
        let (y_sin, y_cos) = (y * self.sin, y * self.cos);
        for (u, px) in out.chunks_exact_mut(3).enumerate() {
            // The hood, its edge included, rolls with the camera: it stays where it is.
            if v as f32 + 1.0 > self.hood[u] {
                continue;
            }
            // Where this pixel's light enters the camera before the roll.
            let (sx, sy) = if self.rolled {
                let (x_cos, x_sin) = (self.turned[0][u], self.turned[1][u]);
                (x_cos - y_sin + cx, x_sin + y_cos + cy)
            } else {
                (u as f32 + 0.5, v as f32 + 0.5)
            };
            let share =
                if self.blurred { self.flow[truncate(sy.max(0.0)).min(HEIGHT - 1)] } else { 0.0 };
            let d = [(sx - self.focus[0]) * share, (sy - self.focus[1]) * share];
            let samples = sample_count(d[0], d[1]);
            if samples == 1 && !self.rolled {
                continue;
            }
            // The light that reached this pixel while the shutter was open came from nearer the
            // focus at first: sample back along the flow.
            let mut sum = Lanes::zero();
            for &t in &STEPS[samples][..samples] {
                sum = sum.add(self.sample(src, sx - d[0] * t, sy - d[1] * t));
            }
            let scale = Lanes::splat(1.0 / samples as f32);
            px.copy_from_slice(&sum.mul(scale).add(Lanes::splat(0.5)).bytes());
        }
    }

    /// The painted image at `(x, y)` (pixel centres at halves), bilinear, kept off the hood.
    ///
    /// The positions are clamped into the frame before they become indices, so the indices'
    /// own clamps change nothing but let the compiler see that every read is in bounds.
    #[inline]
    fn sample(&self, src: &[Texel; WIDTH * HEIGHT], x: f32, y: f32) -> Lanes {
        let x = (x - 0.5).clamp(0.0, (WIDTH - 1) as f32);
        let column = truncate(x + 0.5).min(WIDTH - 1);
        let y = (y - 0.5).clamp(0.0, self.lowest[column]);
        let (x0, y0) = (truncate(x).min(WIDTH - 1), truncate(y).min(HEIGHT - 1));
        let (x1, y1) = ((x0 + 1).min(WIDTH - 1), (y0 + 1).min(HEIGHT - 1));
        let (fx, fy) = (Lanes::splat(x - x0 as f32), Lanes::splat(y - y0 as f32));
        let (upper, lower) = (y0 * WIDTH, y1 * WIDTH);
        let (a, b, c, e) = (src[upper + x0], src[upper + x1], src[lower + x0], src[lower + x1]);
        let top = a.add(b.sub(a).mul(fx));
        let bottom = c.add(e.sub(c).mul(fx));
        top.add(bottom.sub(top).mul(fy))
    }
}

/// How near a whole number a smear's length must lie for the platform's `hypot` to decide its
/// sample count: far wider than any libm's hypot error (a few ulp) for lengths up to
/// [`MAX_SAMPLES`].
const HAIR: f64 = 1e-5;

/// `ceil(hypot(dx, dy))`, clamped to `1..=MAX_SAMPLES`: how many samples a smear of that
/// length takes. The length in f64 decides it exactly unless it lies within a hair of a whole
/// number, where the platform's `hypot` decides, as it alone would; so the count never depends
/// on the shortcut, and the libm call is made for almost no pixel.
#[inline]
fn sample_count(dx: f32, dy: f32) -> usize {
    let squared = f64::from(dx) * f64::from(dx) + f64::from(dy) * f64::from(dy);
    if squared == 0.0 {
        return 1;
    }
    let length = squared.sqrt();
    if length > MAX_SAMPLES as f64 + HAIR {
        return MAX_SAMPLES;
    }
    if (length - length.round()).abs() < HAIR {
        return (dx.hypot(dy).ceil() as usize).clamp(1, MAX_SAMPLES);
    }
    (length.ceil() as usize).clamp(1, MAX_SAMPLES)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The pass written plainly, one pixel and one channel at a time with the libm length and a
    /// division per sample: the fast pass must give its bytes exactly.
    fn plain(motion: &Motion, rgb: &[u8]) -> Vec<u8> {
        let src: Vec<[f32; 3]> = rgb
            .chunks_exact(3)
            .map(|c| [f32::from(c[0]), f32::from(c[1]), f32::from(c[2])])
            .collect();
        let at = |x: f32, y: f32| {
            let x = (x - 0.5).clamp(0.0, (WIDTH - 1) as f32);
            let y = (y - 0.5).clamp(0.0, motion.lowest[((x + 0.5) as usize).min(WIDTH - 1)]);
            let (x0, y0) = (x as usize, y as usize);
            let (x1, y1) = ((x0 + 1).min(WIDTH - 1), (y0 + 1).min(HEIGHT - 1));
            let (fx, fy) = (x - x0 as f32, y - y0 as f32);
            let p = |u: usize, v: usize| src[v * WIDTH + u];
            std::array::from_fn::<f32, 3, _>(|k| {
                let top = p(x0, y0)[k] + (p(x1, y0)[k] - p(x0, y0)[k]) * fx;
                let bottom = p(x0, y1)[k] + (p(x1, y1)[k] - p(x0, y1)[k]) * fx;
                top + (bottom - top) * fy
            })
        };
        let mut out = rgb.to_vec();
        let (cx, cy) = (WIDTH as f32 / 2.0, HEIGHT as f32 / 2.0);
        for v in 0..HEIGHT {
            for u in 0..WIDTH {
                if v as f32 + 1.0 > motion.hood[u] {
                    continue;
                }
                let (x, y) = (u as f32 + 0.5 - cx, v as f32 + 0.5 - cy);
                let (sx, sy) = if motion.rolled {
                    (x * motion.cos - y * motion.sin + cx, x * motion.sin + y * motion.cos + cy)
                } else {
                    (u as f32 + 0.5, v as f32 + 0.5)
                };
                let share = if motion.blurred {
                    motion.flow[(sy.max(0.0) as usize).min(HEIGHT - 1)]
                } else {
                    0.0
                };
                let d = [(sx - motion.focus[0]) * share, (sy - motion.focus[1]) * share];
                let n = (d[0].hypot(d[1]).ceil() as usize).clamp(1, MAX_SAMPLES);
                if n == 1 && !motion.rolled {
                    continue;
                }
                let mut sum = [0f32; 3];
                for i in 0..n {
                    let t = i as f32 / n as f32;
                    let c = at(sx - d[0] * t, sy - d[1] * t);
                    (0..3).for_each(|k| sum[k] += c[k]);
                }
                for k in 0..3 {
                    out[(v * WIDTH + u) * 3 + k] = (sum[k] * (1.0 / n as f32) + 0.5) as u8;
                }
            }
        }
        out
    }

    /// A frame of seeded noise over smooth gradients, so neighbours differ and every rounding
    /// of the interpolation shows in the bytes.
    fn frame(seed: u64) -> Vec<u8> {
        let mut state = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
        (0..WIDTH * HEIGHT * 3)
            .map(|i| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                ((i % 251) as u64 / 2 + (state >> 58)) as u8
            })
            .collect()
    }

    fn motion(roll_rad: f32, travel_share: f32) -> Motion {
        let spec = CameraSpec::dashboard(super::super::CameraId::Center);
        let hood: [f32; WIDTH] = std::array::from_fn(|u| hood_edge(&spec, u).0);
        // A flow that grows towards the bottom as the ground's nearness does.
        let flow: [f32; HEIGHT] = std::array::from_fn(|v| {
            if v < 60 { 0.0 } else { (travel_share * (v - 59) as f32 / 40.0).min(0.25) }
        });
        Motion::with(roll_rad, [WIDTH as f32 / 2.0 + 3.3, 59.6], &flow, travel_share > 0.0, &hood)
    }

    #[test]
    fn the_fast_pass_gives_the_plain_pass_bytes_exactly() {
        let cases = [(0.0, 0.05), (0.03, 0.0), (-0.05, 0.02), (0.08, 0.12), (0.011, 0.25)];
        for (seed, (roll, share)) in cases.into_iter().enumerate() {
            let motion = motion(roll, share);
            let painted = frame(seed as u64);
            let expected = plain(&motion, &painted);
            let passes: [(&str, RowPass); 2] =
                [("dispatched", Motion::row), ("portable", Motion::row_portable)];
            for (name, pass) in passes {
                let mut fast = painted.clone();
                let texels: Vec<Texel> = painted.chunks_exact(3).map(texel).collect();
                motion.apply_rows(&mut fast, &texels, pass);
                let differing = fast.iter().zip(&expected).filter(|(a, b)| a != b).count();
                assert_eq!(differing, 0, "{name}, roll {roll}, flow share {share}: bytes differ");
                assert_ne!(fast, painted, "{name}, roll {roll}, flow share {share}: nothing moved");
            }
        }
    }

    #[test]
    fn the_sample_count_is_the_libm_length_rounded_up() {
        let libm = |dx: f32, dy: f32| (dx.hypot(dy).ceil() as usize).clamp(1, MAX_SAMPLES);
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        for _ in 0..200_000 {
            let (dx, dy) = (next() * 20.0 - 10.0, next() * 20.0 - 10.0);
            assert_eq!(sample_count(dx, dy), libm(dx, dy), "({dx}, {dy})");
        }
        // Lengths on and a hair either side of whole numbers, where rounding decides.
        for n in 0..=9u8 {
            let whole = f32::from(n);
            for dx in [whole, whole.next_up(), whole.next_down(), whole + 1e-6, whole - 1e-6] {
                for dy in [0.0, 1e-4, -3e-4] {
                    assert_eq!(sample_count(dx, dy), libm(dx, dy), "({dx}, {dy})");
                }
            }
        }
        assert_eq!(sample_count(3.0, 4.0), 5);
        assert_eq!(sample_count(0.0, 0.0), 1);
    }
}

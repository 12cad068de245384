//! The camera's own part of the picture: a rig whose three cameras differ a little (focal
//! length, mounting height and tilt), the pitch the suspension adds at speed, and what the
//! sensor does to the light: exposure and white balance drifting slowly, low-sun glare,
//! vignetting, raindrops on the lens and noise; and a strip's rows developed and written out
//! as bytes (and as the motion pass's texels), eight pixels at a time where the CPU has AVX2
//! ([`avx2`]).

#[cfg(target_arch = "x86_64")]
mod avx2;

use super::light::Look;
use super::motion::{self, Texel};
use super::view::View;
use super::{CameraId, CameraSpec, HEIGHT, WIDTH, channel_byte};
use crate::sim::rng::SplitMix64;

/// When and how fast a frame is taken: what the camera's drifts and the suspension follow.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Moment {
    /// Simulation time, seconds.
    pub t_s: f64,
    /// The car's speed, m/s.
    pub speed_mps: f64,
    /// Laps completed (a world randomised per lap draws its look from it).
    pub lap: u32,
    /// The car's sideways acceleration, m/s², positive turning left (the body rolls with it).
    pub lateral_mps2: f64,
}

/// `id`'s camera as this rig mounts it: up to 2 % of focal length, 3 cm of height and half a
/// degree of tilt away from the drawing, at full mismatch, fixed for the session.
pub(super) fn rig(spec: CameraSpec, id: CameraId, look: &Look) -> CameraSpec {
    let m = look.world.camera_mismatch;
    if m <= 0.0 {
        return spec;
    }
    let seed = look.world.seed.unwrap_or(0) ^ (id as u64 + 1).wrapping_mul(0x2545_F491_4F6C_DD1D);
    let mut rng = SplitMix64::new(seed);
    let mut jitter = |amplitude: f64| amplitude * m * rng.range(-1.0, 1.0);
    CameraSpec {
        focal_px: spec.focal_px * (1.0 + jitter(0.02)),
        height_m: spec.height_m + jitter(0.03),
        pitch_deg: spec.pitch_deg + jitter(0.5),
        ..spec
    }
}

/// The camera tilted by the suspension at `moment`: two body modes, growing with speed.
pub(super) fn bounced(spec: &CameraSpec, look: &Look, moment: Moment) -> CameraSpec {
    let amplitude = look.world.suspension_pitch_deg;
    if amplitude <= 0.0 {
        return *spec;
    }
    let tau = std::f64::consts::TAU;
    let phase = (look.layout_seed % 1000) as f64 * 0.001 * tau;
    let t = moment.t_s;
    let at_speed = (moment.speed_mps / 25.0).clamp(0.0, 1.0);
    let wave = 0.6 * (tau * 1.6 * t + phase).sin() + 0.4 * (tau * 3.7 * t + 2.0 * phase).sin();
    CameraSpec { pitch_deg: spec.pitch_deg + amplitude * at_speed * wave, ..*spec }
}

/// What the sensor adds to one frame, worked out once per frame.
#[derive(Debug, Clone)]
pub(super) struct Sensor {
    active: bool,
    gain: [f32; 3],
    vignette: f32,
    /// Each column's squared distance from the centre, in half widths.
    column_r2: [f32; WIDTH],
    noise: f32,
    noise_seed: u64,
    /// Where the sun would be in the image, and how strongly it veils it.
    glare: Option<([f32; 2], f32, [f32; 3])>,
    drops: Vec<Drop>,
}

/// A raindrop on the lens: it blurs what is behind it into a brighter, paler disc.
#[derive(Debug, Clone, Copy)]
struct Drop {
    u: f32,
    v: f32,
    radius: f32,
}

impl Sensor {
    pub(super) fn new(look: &Look, view: &View, spec: &CameraSpec, moment: Moment) -> Self {
        if look.plain {
            // The plain look develops nothing: no per-frame work on its hot path.
            return Self {
                active: false,
                gain: [1.0; 3],
                vignette: 0.0,
                column_r2: [0.0; WIDTH],
                noise: 0.0,
                noise_seed: 0,
                glare: None,
                drops: Vec::new(),
            };
        }
        let w = &look.world;
        let t = moment.t_s;
        let mut phases = SplitMix64::new(look.layout_seed ^ spec.pitch_deg.to_bits());
        let mut wave = |period_s: f64| {
            (std::f64::consts::TAU * t / period_s + phases.range(0.0, std::f64::consts::TAU)).sin()
        };
        let exposure = auto_exposure(look) * 2f64.powf(w.exposure_drift_stops * wave(37.0));
        let mut gain = [0f32; 3];
        for (k, period) in [23.0, 29.0, 31.0].into_iter().enumerate() {
            gain[k] = (exposure * (1.0 + w.white_balance_drift * wave(period))) as f32;
        }
        let drops = if w.rain > 0.0 {
            let mut rng = SplitMix64::new(look.layout_seed ^ 0xD209);
            (0..(w.rain * 14.0).round() as usize)
                .map(|_| Drop {
                    u: rng.range(0.0, WIDTH as f64) as f32,
                    v: rng.range(0.0, HEIGHT as f64) as f32,
                    radius: rng.range(3.0, 9.0) as f32,
                })
                .collect()
        } else {
            Vec::new()
        };
        let glare = glare(look, view);
        Self {
            active: true,
            gain,
            vignette: w.vignette as f32,
            column_r2: std::array::from_fn(|u| {
                let x = (u as f32 + 0.5 - WIDTH as f32 / 2.0) / (WIDTH as f32 / 2.0);
                x * x
            }),
            noise: w.sensor_noise as f32,
            noise_seed: SplitMix64::new((t * 1000.0).round().to_bits() ^ spec.height_m.to_bits())
                .next_u64()
                >> 40,
            glare,
            drops,
        }
    }

    /// Develops row `v` of a strip (columns from `first`) and writes it out: `rgb` gets its
    /// bytes and `texels`, unless empty, the same pixels as texels. The row is left developed.
    pub(super) fn finish_row(
        &self,
        v: usize,
        first: usize,
        row: &mut [[f32; 3]],
        rgb: &mut [u8],
        texels: &mut [Texel],
    ) {
        self.veil(v, first, row);
        #[cfg(target_arch = "x86_64")]
        let done = avx2::finish_row(self, v, first, row, rgb, texels);
        #[cfg(not(target_arch = "x86_64"))]
        let done = 0;
        self.finish_portable(v, first, done, row, rgb, texels);
    }

    /// [`Self::finish_row`]'s work after the veil, from pixel `from` of the row on, one pixel at
    /// a time.
    fn finish_portable(
        &self,
        v: usize,
        first: usize,
        from: usize,
        row: &mut [[f32; 3]],
        rgb: &mut [u8],
        texels: &mut [Texel],
    ) {
        if self.active {
            self.expose(v, first, from, row);
        }
        let bytes = rgb.chunks_exact_mut(3).zip(row.iter()).skip(from);
        for (out, px) in bytes {
            for (c, &x) in out.iter_mut().zip(px) {
                *c = channel_byte(x);
            }
        }
        for (t, px) in texels.iter_mut().zip(rgb.chunks_exact(3)).skip(from) {
            *t = motion::texel(px);
        }
    }

    /// The light the lens adds to row `v` (columns from `first`) in place: low-sun glare and the
    /// raindrops on it.
    fn veil(&self, v: usize, first: usize, row: &mut [[f32; 3]]) {
        if !self.active {
            return;
        }
        let vf = v as f32 + 0.5;
        if let Some((at, strength, colour)) = &self.glare {
            for (k, px) in row.iter_mut().enumerate() {
                let u = (first + k) as f32 + 0.5;
                // Veiling glare falls off about as the inverse square of the angle to the sun.
                let r2 = ((u - at[0]).powi(2) + (vf - at[1]).powi(2)) * (1.0 / 2500.0);
                let veil = strength * (0.08 + 0.5 / (1.0 + r2));
                for i in 0..3 {
                    px[i] += colour[i] * veil;
                }
            }
        }
        // Only the drops across this row, and only their own columns.
        for drop in self.drops.iter().filter(|d| (vf - d.v).abs() < d.radius) {
            let lo = ((drop.u - drop.radius).max(first as f32) as usize).max(first);
            let hi = ((drop.u + drop.radius + 1.0) as usize).min(first + row.len());
            for u in lo..hi {
                let r2 = ((u as f32 + 0.5 - drop.u).powi(2) + (vf - drop.v).powi(2))
                    / (drop.radius * drop.radius);
                if r2 < 1.0 {
                    let c = &mut row[u - first];
                    let mean = (c[0] + c[1] + c[2]) / 3.0;
                    let a = 0.55 * (1.0 - r2);
                    for ch in c.iter_mut() {
                        *ch += (mean * 1.15 + 0.05 - *ch) * a;
                    }
                }
            }
        }
    }

    /// Exposure, white balance, vignetting and noise on pixels `from..` of row `v` (columns
    /// from `first`), in place.
    fn expose(&self, v: usize, first: usize, from: usize, row: &mut [[f32; 3]]) {
        let vf = v as f32 + 0.5;
        // Exposure, white balance and vignetting in one gain a pixel, then the sensor's noise:
        // the shared table read from this frame's own offset, along a stride that no image
        // row or column repeats.
        let y = (vf - HEIGHT as f32 / 2.0) / (HEIGHT as f32 / 2.0);
        let row_r2 = 0.5 * y * y;
        let edge = 0.6 * self.vignette;
        let table = noise_along_stride();
        let start = (v * WIDTH + first) as u64 + self.noise_seed * STRIDE_INVERSE;
        let scale = self.noise * NOISE_UNIT;
        let columns = &self.column_r2[first..first + row.len()];
        for (k, (px, x2)) in row.iter_mut().zip(columns).enumerate().skip(from) {
            let r2 = x2 + row_r2;
            let fall = 1.0 - edge * r2 * r2;
            let n = table[((start + k as u64) as usize) & (NOISE_TABLE - 1)];
            for i in 0..3 {
                px[i] = px[i] * self.gain[i] * fall + scale * f32::from(n[i]);
            }
        }
    }
}

/// The camera's automatic exposure: it opens up as the light on the road falls (a low sun,
/// cloud), most of the way back to the exposure of a road in clear afternoon sun.
fn auto_exposure(look: &Look) -> f64 {
    let [r, g, b] = look.sunlit;
    let road = f64::from(0.3 * r + 0.59 * g + 0.11 * b);
    if road <= 0.0 { 1.0 } else { road.recip().powf(0.6) }
}

/// The low sun in front of the camera veils the image: where its position falls (it may be
/// outside the frame) and how strongly.
fn glare(look: &Look, view: &View) -> Option<([f32; 2], f32, [f32; 3])> {
    if look.glow == [0.0; 3] {
        return None;
    }
    let [sx, sy, sz] = look.sun;
    let ahead = sx * view.fwd[0] + sy * view.fwd[1];
    let facing = ahead * view.cos_p - sz * view.sin_p;
    if facing < 0.5 {
        return None;
    }
    let side = sx * view.right[0] + sy * view.right[1];
    let up = ahead * view.sin_p + sz * view.cos_p;
    let at = [view.cx + view.focal * side / facing, view.cy - view.focal * up / facing];
    let low = (1.0 - look.sun[2] / 0.7).clamp(0.0, 1.0);
    let strength = 0.5 * low * ((facing - 0.5) / 0.5);
    (strength > 0.0).then_some((at, strength, look.glow))
}

/// Entries of the noise table (a power of two), the stride it is read along, and the size of
/// one table step in standard deviations.
const NOISE_TABLE: usize = 1 << 16;
const NOISE_STRIDE: u64 = 40_503;
const NOISE_UNIT: f32 = 1.0 / 32.0;

/// `NOISE_STRIDE`'s inverse modulo the table's size: `NOISE_STRIDE * STRIDE_INVERSE` is 1
/// modulo `NOISE_TABLE` (the stride is odd, so it has one; Newton's iteration doubles the
/// correct low bits each step, from 3 bits at the start).
const STRIDE_INVERSE: u64 = {
    let mut inverse = NOISE_STRIDE;
    let mut i = 0;
    while i < 5 {
        inverse = inverse.wrapping_mul(2u64.wrapping_sub(NOISE_STRIDE.wrapping_mul(inverse)));
        i += 1;
    }
    inverse % NOISE_TABLE as u64
};
const _: () = assert!(NOISE_STRIDE * STRIDE_INVERSE % NOISE_TABLE as u64 == 1);

/// Sensor noise, three channels an entry, each about normal with a deviation of 32 steps (a
/// sum of four uniforms, scaled): pixel `p` of a frame with seed `seed` reads entry `(p *
/// NOISE_STRIDE + seed) mod NOISE_TABLE`.
fn noise_table() -> Vec<[i8; 3]> {
    let mut rng = SplitMix64::new(0x5E45_0A15);
    let mut normal = || {
        let sum: f64 = (0..4).map(|_| rng.next_f64()).sum();
        // Four uniforms on [0, 1): mean 2, variance 1/3.
        ((sum - 2.0) * 3f64.sqrt() * 32.0).round().clamp(-127.0, 127.0) as i8
    };
    (0..NOISE_TABLE).map(|_| [normal(), normal(), normal()]).collect()
}

/// [`noise_table`] in the order a row reads it, made once: entry `j` is the table's entry `j *
/// NOISE_STRIDE`. Pixel `p` then reads entry `p + seed * STRIDE_INVERSE` (both modulo the size),
/// the same noise, but neighbouring pixels read neighbouring entries instead of one a stride
/// apart: a row's noise is a few cache lines, not a line a pixel.
fn noise_along_stride() -> &'static [[i8; 3]] {
    static TABLE: std::sync::OnceLock<Vec<[i8; 3]>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let table = noise_table();
        (0..NOISE_TABLE as u64)
            .map(|j| table[(j * NOISE_STRIDE) as usize & (NOISE_TABLE - 1)])
            .collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_noise_read_along_the_stride_is_the_noise_of_the_table() {
        let table = noise_table();
        let along = noise_along_stride();
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        for p in (0..(WIDTH * HEIGHT) as u64).step_by(7) {
            seed = SplitMix64::new(seed).next_u64() >> 40;
            let direct = table[((p * NOISE_STRIDE + seed) as usize) & (NOISE_TABLE - 1)];
            let reordered = along[((p + seed * STRIDE_INVERSE) as usize) & (NOISE_TABLE - 1)];
            assert_eq!(direct, reordered, "pixel {p}, seed {seed}");
        }
        assert_ne!(table[..64], along[..64], "the reordering moved nothing");
    }

    #[test]
    fn a_row_finished_at_once_gives_each_pixel_its_own_bytes_and_texels() {
        use crate::sim::camera::Pose;
        use crate::sim::track::Track;
        use crate::sim::world::World;
        if std::env::var_os("CI").is_some() {
            // Else this would compare the scalar pass with itself.
            assert!(std::arch::is_x86_feature_detected!("avx2"), "CI runs on CPUs with AVX2");
        }
        let track = Track::builtin("technical").unwrap();
        let mut rng = SplitMix64::new(0x0DE7_E10B);
        for world in [
            "",
            "light = \"sun\"\nsun_elevation_deg = 6\nsun_azimuth_deg = 0\nrain = 0.7\n\
                       sensor_noise = 0.2\nvignette = 0.8\nexposure_drift_stops = 0.5\n\
                       white_balance_drift = 0.1\nseed = 2\n",
        ] {
            let world = World::from_toml(world, "t").unwrap();
            let look = Look::new(&track, &world.look(0));
            let spec = CameraSpec::dashboard(CameraId::Center);
            let view = View::new(Pose { x: 0.0, y: 0.0, heading: 0.0 }, &spec);
            for case in 0..3000 {
                let moment = Moment { t_s: rng.range(0.0, 1000.0), ..Moment::default() };
                let mut sensor = Sensor::new(&look, &view, &spec, moment);
                // Every row a strip can start at and lengths with and without a tail; values
                // beyond 0..=1 and the odd NaN, as painting can make.
                let v = case % HEIGHT;
                let len = [40, 43, 8, 5][case % 4];
                let first = (rng.next_u64() as usize) % (WIDTH - len + 1);
                if case % 3 == 0 {
                    // A group whose noise runs round the table's end: the row starts at entry
                    // `end` (a seed `s` starts it `s * STRIDE_INVERSE` on).
                    let end = NOISE_TABLE as u64 - 1 - rng.next_u64() % 40;
                    let offset = end.wrapping_sub((v * WIDTH + first) as u64);
                    sensor.noise_seed = offset.wrapping_mul(NOISE_STRIDE) % NOISE_TABLE as u64;
                }
                let row: Vec<[f32; 3]> = (0..len)
                    .map(|k| {
                        std::array::from_fn(|c| match (k + c + case) % 97 {
                            0 => f32::NAN,
                            1 => -0.3,
                            2 => 1.7,
                            _ => rng.next_f64() as f32,
                        })
                    })
                    .collect();
                let finish = |vector: bool| {
                    let mut row = row.clone();
                    let mut rgb = vec![0u8; 3 * len];
                    let mut texels = vec![Texel::zero(); len];
                    if vector {
                        sensor.finish_row(v, first, &mut row, &mut rgb, &mut texels);
                    } else {
                        sensor.veil(v, first, &mut row);
                        sensor.finish_portable(v, first, 0, &mut row, &mut rgb, &mut texels);
                    }
                    let floats: Vec<u32> = row.as_flattened().iter().map(|x| x.to_bits()).collect();
                    (rgb, texels.iter().map(|t| format!("{t:?}")).collect::<Vec<_>>(), floats)
                };
                let (want, got) = (finish(false), finish(true));
                assert_eq!(got.0, want.0, "case {case}: row {v}, columns {first}+{len}: bytes");
                assert_eq!(got.1, want.1, "case {case}: texels");
                assert_eq!(got.2, want.2, "case {case}: the developed row");
            }
        }
    }
}

//! The sky: its gradient, the sun's glow and disc, and the hills on the horizon, whose
//! silhouette turns with the car.

use super::light::Look;
use super::{View, WIDTH, coverage, lerp3};

/// Per-column sky data for one frame: the hill silhouette (a fixed function of world azimuth,
/// so it turns with the car and gives a rotation cue) and the horizontal length of each column's
/// ray, which turns a row's vertical ray component into an elevation angle.
pub(super) struct SkyColumns {
    hill: [f32; WIDTH],
    a2: [f32; WIDTH],
    a2_max: f32,
}

/// The hill profile's highest elevation (the sum of its amplitudes), radians.
const HILL_MAX: f32 = 0.028 + 0.012 + 0.008 + 0.004;

impl SkyColumns {
    /// The profile for columns `cols` (others stay zero).
    pub(super) fn new(view: &View, cols: std::ops::Range<usize>) -> Self {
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
    pub(super) fn fill_row(
        &self,
        look: &Look,
        view: &View,
        b_top: f32,
        b_bot: f32,
        first: usize,
        row: &mut [[f32; 3]],
    ) {
        let b_mid = 0.5 * (b_top + b_bot);
        let center_elevation = (-view.descent(b_mid)).atan2(view.cos_p - b_mid * view.sin_p);
        let sky =
            lerp3(look.sky_horizon, look.sky_top, (center_elevation / 0.6).clamp(0.0, 1.0).sqrt());
        let hills = lerp3(look.hills, look.haze, 0.35);
        if look.glow != [0.0; 3] {
            Self::fill_row_in_sun(look, view, b_mid, first, row, sky);
        }
        let (h_top, h_bot) = (view.cos_p - b_top * view.sin_p, view.cos_p - b_bot * view.sin_p);
        let (up_top, up_bot) = (-view.descent(b_top), -view.descent(b_bot));
        // Rows wholly above the highest hill are plain sky (the widest column sees lowest).
        let glow = look.glow != [0.0; 3];
        if up_bot / (h_bot * h_bot + self.a2_max).sqrt() > HILL_MAX {
            if !glow {
                row.fill(sky);
            }
            return;
        }
        for (k, px) in row.iter_mut().enumerate() {
            let u = first + k;
            // Small-angle elevation: the hills stand a few degrees above the horizon at most.
            let e_top = up_top / (h_top * h_top + self.a2[u]).sqrt();
            let e_bot = up_bot / (h_bot * h_bot + self.a2[u]).sqrt();
            let cover = coverage(f32::MIN, self.hill[u], e_bot, e_top);
            let behind = if glow { *px } else { sky };
            *px = if cover > 0.0 { lerp3(behind, hills, cover) } else { behind };
        }
    }

    /// The sky of one row with the sun's glow and disc in it.
    fn fill_row_in_sun(
        look: &Look,
        view: &View,
        b: f32,
        first: usize,
        row: &mut [[f32; 3]],
        sky: [f32; 3],
    ) {
        let forward = view.cos_p - b * view.sin_p;
        let up = -view.descent(b);
        let [sx, sy, sz] = look.sun;
        let ahead = sx * view.fwd[0] + sy * view.fwd[1];
        let side = sx * view.right[0] + sy * view.right[1];
        for (k, px) in row.iter_mut().enumerate() {
            let a = view.a((first + k) as f32 + 0.5);
            let norm = (forward * forward + a * a + up * up).sqrt();
            let cos = (ahead * forward + side * a + sz * up) / norm;
            // Away from the sun the glow is below a level's worth: leave the sky as it is.
            if cos < 0.2 {
                *px = sky;
                continue;
            }
            // A tight glow and a broad one, falling off with the angle's square (1 - cos).
            let x = 1.0 - cos;
            let halo = 0.25 / (1.0 + 30.0 * x).powi(2) + 0.1 / (1.0 + 4.0 * x).powi(2);
            let disc = ((cos - 0.999_95) / 0.000_03).clamp(0.0, 1.0) * 1.5;
            let amount = halo + disc;
            *px = [
                sky[0] + look.glow[0] * amount,
                sky[1] + look.glow[1] * amount,
                sky[2] + look.glow[2] * amount,
            ];
        }
    }
}

//! Camera geometry for one frame (where each pixel row meets the ground, where a world point
//! lands in the image) and the box-filter coverage helpers every feature is drawn with.

use super::{CameraSpec, HEIGHT, Pose, WIDTH};

/// Camera geometry for one frame: position, basis and the per-row ray parameters.
#[derive(Debug, Clone, Copy)]
pub(super) struct View {
    /// Camera position on the ground plane.
    pub(super) x: f32,
    pub(super) y: f32,
    pub(super) height: f32,
    /// Ground-plane forward and right unit vectors.
    pub(super) fwd: [f32; 2],
    pub(super) right: [f32; 2],
    pub(super) sin_p: f32,
    pub(super) cos_p: f32,
    pub(super) focal: f32,
    pub(super) cx: f32,
    pub(super) cy: f32,
    pub(super) heading: f32,
    /// The car's centre on the ground (its shadow is drawn around it).
    pub(super) car: [f32; 2],
}

impl View {
    pub(super) fn new(pose: Pose, spec: &CameraSpec) -> Self {
        let (sh, ch) = pose.heading.sin_cos();
        let fwd = [ch, sh];
        let right = [sh, -ch];
        let x = pose.x + fwd[0] * spec.forward_m + right[0] * spec.right_m;
        let y = pose.y + fwd[1] * spec.forward_m + right[1] * spec.right_m;
        let (sin_p, cos_p) = spec.pitch_deg.to_radians().sin_cos();
        Self {
            x: x as f32,
            y: y as f32,
            height: spec.height_m as f32,
            fwd: [fwd[0] as f32, fwd[1] as f32],
            right: [right[0] as f32, right[1] as f32],
            sin_p: sin_p as f32,
            cos_p: cos_p as f32,
            focal: spec.focal_px as f32,
            cx: WIDTH as f32 / 2.0,
            cy: HEIGHT as f32 / 2.0,
            heading: pose.heading as f32,
            car: [pose.x as f32, pose.y as f32],
        }
    }

    /// Normalised row coordinate of image row edge or centre `v`.
    pub(super) fn b(&self, v: f32) -> f32 {
        (v - self.cy) / self.focal
    }

    /// Normalised column coordinate.
    pub(super) fn a(&self, u: f32) -> f32 {
        (u - self.cx) / self.focal
    }

    /// How fast a ray of row `b` descends per unit of its forward ground distance; positive
    /// below the horizon.
    pub(super) fn descent(&self, b: f32) -> f32 {
        self.sin_p + b * self.cos_p
    }

    /// Forward ground distance where a ray of row `b` meets the ground (below the horizon).
    pub(super) fn ground_z(&self, b: f32) -> f32 {
        self.height * (self.cos_p - b * self.sin_p) / self.descent(b)
    }

    /// The row coordinate whose ray meets the ground `z` ahead: the inverse of
    /// [`Self::ground_z`].
    pub(super) fn b_at_ground_z(&self, z: f32) -> f32 {
        (self.height * self.cos_p - z * self.sin_p) / (z * self.cos_p + self.height * self.sin_p)
    }

    /// Image row of the horizon.
    pub(super) fn horizon_row(&self) -> f32 {
        self.cy - self.focal * self.sin_p / self.cos_p
    }

    /// Projects a world point at height `z` to image `(u, v)` and its depth along the axis.
    pub(super) fn project(&self, wx: f32, wy: f32, z: f32) -> Option<(f32, f32, f32)> {
        let dx = wx - self.x;
        let dy = wy - self.y;
        let ahead = dx * self.fwd[0] + dy * self.fwd[1];
        let side = dx * self.right[0] + dy * self.right[1];
        let up = z - self.height;
        let depth = ahead * self.cos_p - up * self.sin_p;
        if depth < 0.5 {
            return None;
        }
        let cam_up = ahead * self.sin_p + up * self.cos_p;
        Some((self.cx + self.focal * side / depth, self.cy - self.focal * cam_up / depth, depth))
    }
}

pub(super) fn lerp3(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t]
}

/// `colour` laid over `under`, covering `cover` of the pixel: exactly `colour` where it covers
/// the pixel wholly, since a blend at full cover keeps the last bits of what lay under it (and
/// under the hood, that is a past frame's pixel).
#[inline]
pub(super) fn cover_with(under: [f32; 3], colour: [f32; 3], cover: f32) -> [f32; 3] {
    if cover >= 1.0 { colour } else { lerp3(under, colour, cover) }
}

/// `floor` without a libm call (baseline x86-64 has no rounding instruction); exact for the
/// magnitudes a frame sees.
#[inline]
pub(super) fn fast_floor(x: f32) -> f32 {
    let i = x as i32 as f32;
    if i > x { i - 1.0 } else { i }
}

/// Fraction of `[lo, hi]` covered by `[a, b]`; a point sample when the interval is degenerate.
#[inline]
pub(super) fn coverage(a: f32, b: f32, lo: f32, hi: f32) -> f32 {
    let width = hi - lo;
    if width < 1e-4 {
        let mid = 0.5 * (lo + hi);
        return if mid >= a && mid <= b { 1.0 } else { 0.0 };
    }
    ((b.min(hi) - a.max(lo)) / width).clamp(0.0, 1.0)
}

/// Fraction of `[lo, hi]` covered by a square wave that is on for `[0, duty)` of every `period`.
#[inline]
pub(super) fn periodic_coverage(period: f32, duty: f32, lo: f32, hi: f32) -> f32 {
    let integral = |x: f32| {
        let k = fast_floor(x / period);
        k * duty + (x - k * period).min(duty)
    };
    let width = hi - lo;
    if width < 1e-4 {
        return if (lo.rem_euclid(period)) < duty { 1.0 } else { 0.0 };
    }
    ((integral(hi) - integral(lo)) / width).clamp(0.0, 1.0)
}

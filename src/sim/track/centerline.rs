//! The centerline: control points smoothed into a closed curve, resampled at a fixed spacing.
//!
//! Smoothing is a closed centripetal Catmull-Rom spline (it passes through every control point
//! and never forms cusps or loops between them). The curve is then resampled every
//! [`SAMPLE_SPACING_M`] of arc length, so that distance along the lap (`s`) indexes the samples
//! directly and every later lookup is O(1).

use std::f64::consts::PI;

/// Spacing of the resampled centerline.
pub const SAMPLE_SPACING_M: f64 = 0.5;
/// Spline evaluations per control-point segment before resampling.
const DENSE_STEPS: usize = 64;

/// A closed centerline sampled every [`SAMPLE_SPACING_M`].
#[derive(Debug, Clone)]
pub struct Centerline {
    /// Sample positions; sample `i` lies at `s = i * spacing`.
    pub points: Vec<[f64; 2]>,
    /// Unit tangent angle at each sample, radians.
    pub heading: Vec<f64>,
    /// Signed curvature (1/m, positive = turning left) at each sample.
    pub curvature: Vec<f64>,
    /// Actual spacing (the lap length divided by the sample count).
    pub spacing: f64,
    /// Lap length.
    pub length: f64,
}

/// A point expressed relative to the centerline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackPoint {
    /// Distance along the lap, `[0, length)`.
    pub s: f64,
    /// Signed lateral offset, positive to the left of the driving direction.
    pub d: f64,
}

impl Centerline {
    /// Smooths `controls` into a closed curve and resamples it, starting at the curve point
    /// nearest `start` (so `s = 0` is the start/finish line).
    pub fn from_controls(controls: &[[f64; 2]], start: [f64; 2]) -> Self {
        let dense = dense_polyline(controls);
        let mut cumulative = Vec::with_capacity(dense.len() + 1);
        let mut total = 0.0;
        cumulative.push(0.0);
        for i in 0..dense.len() {
            total += dist(dense[i], dense[(i + 1) % dense.len()]);
            cumulative.push(total);
        }
        let start_s = nearest_on_polyline(&dense, &cumulative, start);
        let count = (total / SAMPLE_SPACING_M).round().max(8.0) as usize;
        let spacing = total / count as f64;
        let mut points = Vec::with_capacity(count);
        let mut seg = 0;
        for i in 0..count {
            let target = (start_s + i as f64 * spacing) % total;
            // Samples advance monotonically except at the one wrap, where the search restarts.
            if cumulative[seg] > target {
                seg = 0;
            }
            while cumulative[seg + 1] < target {
                seg += 1;
            }
            let seg_len = cumulative[seg + 1] - cumulative[seg];
            let t = if seg_len > 0.0 { (target - cumulative[seg]) / seg_len } else { 0.0 };
            points.push(lerp2(dense[seg], dense[(seg + 1) % dense.len()], t));
        }
        let heading: Vec<f64> = (0..count)
            .map(|i| {
                let a = points[(i + count - 1) % count];
                let b = points[(i + 1) % count];
                (b[1] - a[1]).atan2(b[0] - a[0])
            })
            .collect();
        let raw_curvature: Vec<f64> = (0..count)
            .map(|i| wrap_angle(heading[(i + 1) % count] - heading[(i + count - 1) % count]))
            .map(|dh| dh / (2.0 * spacing))
            .collect();
        // A short moving average removes the small curvature steps at the spline knots.
        let half = 6usize;
        let curvature = (0..count)
            .map(|i| {
                let sum: f64 =
                    (0..=2 * half).map(|k| raw_curvature[(i + count + k - half) % count]).sum();
                sum / (2 * half + 1) as f64
            })
            .collect();
        Self { points, heading, curvature, spacing, length: total }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there are no samples (never true for a built track).
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Wraps any distance into `[0, length)`.
    pub fn wrap_s(&self, s: f64) -> f64 {
        s.rem_euclid(self.length)
    }

    /// Signed shortest difference `b - a` along the loop.
    pub fn delta_s(&self, a: f64, b: f64) -> f64 {
        let mut diff = (b - a).rem_euclid(self.length);
        if diff > self.length / 2.0 {
            diff -= self.length;
        }
        diff
    }

    fn index_and_frac(&self, s: f64) -> (usize, usize, f64) {
        let x = self.wrap_s(s) / self.spacing;
        let i = (x.floor() as usize) % self.len();
        (i, (i + 1) % self.len(), x - x.floor())
    }

    /// Centerline position at `s`.
    pub fn position(&self, s: f64) -> [f64; 2] {
        let (i, j, t) = self.index_and_frac(s);
        lerp2(self.points[i], self.points[j], t)
    }

    /// Tangent angle at `s`.
    pub fn heading_at(&self, s: f64) -> f64 {
        let (i, j, t) = self.index_and_frac(s);
        self.heading[i] + wrap_angle(self.heading[j] - self.heading[i]) * t
    }

    /// Curvature at `s`.
    pub fn curvature_at(&self, s: f64) -> f64 {
        let (i, j, t) = self.index_and_frac(s);
        self.curvature[i] * (1.0 - t) + self.curvature[j] * t
    }

    /// World position of the track point `(s, d)`.
    pub fn world(&self, tp: TrackPoint) -> [f64; 2] {
        let c = self.position(tp.s);
        let h = self.heading_at(tp.s);
        [c[0] - h.sin() * tp.d, c[1] + h.cos() * tp.d]
    }

    /// Projects `p` onto the centerline, searching `window_m` either side of `hint_s`. The car
    /// moves less than a metre per physics step, so a small window is exact and O(1).
    pub fn project_near(&self, p: [f64; 2], hint_s: f64, window_m: f64) -> TrackPoint {
        let n = self.len() as isize;
        let center = (self.wrap_s(hint_s) / self.spacing).round() as isize;
        let reach = (window_m / self.spacing).ceil() as isize;
        let mut best = (f64::INFINITY, 0usize);
        for k in -reach..=reach {
            let i = (center + k).rem_euclid(n) as usize;
            let d2 = dist2(self.points[i], p);
            if d2 < best.0 {
                best = (d2, i);
            }
        }
        self.refine(p, best.1)
    }

    /// Projects `p` onto the nearest part of the whole centerline.
    pub fn project(&self, p: [f64; 2]) -> TrackPoint {
        let mut best = (f64::INFINITY, 0usize);
        for (i, q) in self.points.iter().enumerate() {
            let d2 = dist2(*q, p);
            if d2 < best.0 {
                best = (d2, i);
            }
        }
        self.refine(p, best.1)
    }

    /// Exact projection onto the two segments around sample `i`.
    fn refine(&self, p: [f64; 2], i: usize) -> TrackPoint {
        let n = self.len();
        let mut best = (f64::INFINITY, 0.0, 0.0);
        for (a, b) in [((i + n - 1) % n, i), (i, (i + 1) % n)] {
            let pa = self.points[a];
            let pb = self.points[b];
            let ab = [pb[0] - pa[0], pb[1] - pa[1]];
            let len2 = ab[0] * ab[0] + ab[1] * ab[1];
            let t = (((p[0] - pa[0]) * ab[0] + (p[1] - pa[1]) * ab[1]) / len2).clamp(0.0, 1.0);
            let q = lerp2(pa, pb, t);
            let d2 = dist2(p, q);
            if d2 < best.0 {
                let cross = ab[0] * (p[1] - pa[1]) - ab[1] * (p[0] - pa[0]);
                let d = d2.sqrt() * cross.signum();
                best = (d2, self.wrap_s((a as f64 + t) * self.spacing), d);
            }
        }
        TrackPoint { s: best.1, d: best.2 }
    }

    /// Twice the signed area; positive when the loop runs counterclockwise (left turns).
    pub fn signed_area2(&self) -> f64 {
        let n = self.len();
        (0..n)
            .map(|i| {
                let a = self.points[i];
                let b = self.points[(i + 1) % n];
                a[0] * b[1] - b[0] * a[1]
            })
            .sum()
    }
}

/// Evaluates the closed centripetal Catmull-Rom spline densely.
fn dense_polyline(controls: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let n = controls.len();
    let mut out = Vec::with_capacity(n * DENSE_STEPS);
    for i in 0..n {
        let p0 = controls[(i + n - 1) % n];
        let p1 = controls[i];
        let p2 = controls[(i + 1) % n];
        let p3 = controls[(i + 2) % n];
        let t0 = 0.0;
        let t1 = t0 + dist(p0, p1).sqrt().max(1e-6);
        let t2 = t1 + dist(p1, p2).sqrt().max(1e-6);
        let t3 = t2 + dist(p2, p3).sqrt().max(1e-6);
        for k in 0..DENSE_STEPS {
            let t = t1 + (t2 - t1) * k as f64 / DENSE_STEPS as f64;
            let a1 = mix(p0, p1, t0, t1, t);
            let a2 = mix(p1, p2, t1, t2, t);
            let a3 = mix(p2, p3, t2, t3, t);
            let b1 = mix(a1, a2, t0, t2, t);
            let b2 = mix(a2, a3, t1, t3, t);
            out.push(mix(b1, b2, t1, t2, t));
        }
    }
    out
}

/// Barry-Goldman pyramid step: the point at `t` on the line through `a` (at `ta`) and `b`.
fn mix(a: [f64; 2], b: [f64; 2], ta: f64, tb: f64, t: f64) -> [f64; 2] {
    let wa = (tb - t) / (tb - ta);
    let wb = (t - ta) / (tb - ta);
    [a[0] * wa + b[0] * wb, a[1] * wa + b[1] * wb]
}

fn nearest_on_polyline(dense: &[[f64; 2]], cumulative: &[f64], p: [f64; 2]) -> f64 {
    let mut best = (f64::INFINITY, 0.0);
    for i in 0..dense.len() {
        let a = dense[i];
        let b = dense[(i + 1) % dense.len()];
        let ab = [b[0] - a[0], b[1] - a[1]];
        let len2 = (ab[0] * ab[0] + ab[1] * ab[1]).max(1e-12);
        let t = (((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / len2).clamp(0.0, 1.0);
        let d2 = dist2(p, lerp2(a, b, t));
        if d2 < best.0 {
            best = (d2, cumulative[i] + t * (cumulative[i + 1] - cumulative[i]));
        }
    }
    best.1
}

/// Wraps an angle into `(-pi, pi]`.
pub fn wrap_angle(a: f64) -> f64 {
    let mut x = (a + PI).rem_euclid(2.0 * PI) - PI;
    if x <= -PI {
        x += 2.0 * PI;
    }
    x
}

fn lerp2(a: [f64; 2], b: [f64; 2], t: f64) -> [f64; 2] {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]
}

fn dist2(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    dist2(a, b).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle(radius: f64, n: usize) -> Vec<[f64; 2]> {
        (0..n)
            .map(|i| {
                let a = 2.0 * PI * i as f64 / n as f64;
                [radius * a.cos(), radius * a.sin()]
            })
            .collect()
    }

    #[test]
    fn a_circle_keeps_its_length_and_curvature() {
        let c = Centerline::from_controls(&circle(100.0, 24), [100.0, 0.0]);
        assert!((c.length - 2.0 * PI * 100.0).abs() < 1.0, "length {}", c.length);
        for k in &c.curvature {
            assert!((k - 0.01).abs() < 0.0005, "curvature {k}");
        }
        assert!(c.signed_area2() > 0.0);
        let p = c.position(0.0);
        assert!((p[0] - 100.0).abs() < 0.1 && p[1].abs() < 0.1, "start {p:?}");
    }

    #[test]
    fn projection_round_trips_world_points() {
        let c = Centerline::from_controls(&circle(80.0, 16), [0.0, 80.0]);
        for (s, d) in [(3.0, 1.5), (200.0, -4.0), (c.length - 1.0, 2.0)] {
            let w = c.world(TrackPoint { s, d });
            let back = c.project(w);
            assert!(c.delta_s(back.s, s).abs() < 0.05, "s {s} -> {}", back.s);
            assert!((back.d - d).abs() < 0.05, "d {d} -> {}", back.d);
            let near = c.project_near(w, s + 3.0, 10.0);
            assert!((near.d - d).abs() < 0.05);
        }
    }
}

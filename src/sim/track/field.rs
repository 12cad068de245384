//! A precomputed grid that answers "where is this world point relative to the track" in O(1).
//!
//! The renderer asks that question for every pixel corner of every frame (about 50,000 times per
//! camera), far too often for a centerline search. The grid stores, for each 2 m cell within
//! [`FIELD_BAND_M`] of the centerline, the exact `(s, d)` of the cell corner; lookups interpolate
//! bilinearly. That is exact to a few millimetres: `s` and `d` are smooth, and the interpolation
//! error is about `cell^2 / 8` times the curvature (under 7 mm on a 94 m hairpin). Each cell
//! keeps its four corners together (32 bytes), so a lookup reads one cache line; with 2 m cells a
//! whole track's grid is a few megabytes.
//! Cells farther out are empty, and so are cells that straddle the medial axis between two parts
//! of the track (where `d` jumps): the renderer draws both as plain far-field ground.

use super::centerline::Centerline;

/// How far either side of the centerline the grid reaches.
pub const FIELD_BAND_M: f64 = 48.0;
/// Grid cell size.
const CELL_M: f64 = 2.0;

/// The `(s, d)` grid of one track.
#[derive(Debug, Clone)]
pub struct TrackField {
    origin: [f64; 2],
    width: usize,
    height: usize,
    inv_cell: f64,
    lap_length: f32,
    /// Per cell, its four corners' `(s, d)` as the lookup interpolates them.
    quads: Vec<Quad>,
}

/// A cell's corners (its own, the next in x, the next in y, the diagonal): `s` unwrapped around
/// the start/finish line to be continuous, and `d`. `s[0]` is `NaN` where the cell cannot be
/// interpolated (a corner out of reach, or corners across a jump between two parts of the
/// track). The lookup reads one of these per pixel instead of four cells from two rows, and
/// everything that depends only on the corners is decided here, once per cell.
#[derive(Debug, Clone, Copy)]
struct Quad {
    s: [f32; 4],
    d: [f32; 4],
}

impl Quad {
    const EMPTY: Self = Self { s: [f32::NAN; 4], d: [f32::NAN; 4] };
}

impl TrackField {
    /// Builds the grid by stamping every centerline sample's neighbourhood and keeping, per
    /// cell, the nearest sample.
    pub fn build(line: &Centerline) -> Self {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &line.points {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let margin = FIELD_BAND_M + 2.0;
        let origin = [lo[0] - margin, lo[1] - margin];
        let width = ((hi[0] - lo[0] + 2.0 * margin) / CELL_M).ceil() as usize + 1;
        let height = ((hi[1] - lo[1] + 2.0 * margin) / CELL_M).ceil() as usize + 1;
        let mut cells = vec![[f32::NAN; 2]; width * height];
        let mut best = vec![f32::INFINITY; width * height];
        let steps = (FIELD_BAND_M / (CELL_M * 0.5)) as i64;
        for (i, c) in line.points.iter().enumerate() {
            let h = line.heading[i];
            let (tx, ty) = (h.cos(), h.sin());
            let s_i = i as f64 * line.spacing;
            for k in -steps..=steps {
                let off = k as f64 * CELL_M * 0.5;
                let px = c[0] - ty * off;
                let py = c[1] + tx * off;
                let cx = ((px - origin[0]) / CELL_M).floor() as i64;
                let cy = ((py - origin[1]) / CELL_M).floor() as i64;
                for gy in cy - 1..=cy + 1 {
                    for gx in cx - 1..=cx + 1 {
                        if gx < 0 || gy < 0 || gx >= width as i64 || gy >= height as i64 {
                            continue;
                        }
                        let idx = gy as usize * width + gx as usize;
                        let qx = origin[0] + gx as f64 * CELL_M - c[0];
                        let qy = origin[1] + gy as f64 * CELL_M - c[1];
                        let d2 = (qx * qx + qy * qy) as f32;
                        if d2 < best[idx] {
                            let along = qx * tx + qy * ty;
                            let across = -qx * ty + qy * tx;
                            if across.abs() > FIELD_BAND_M {
                                continue;
                            }
                            best[idx] = d2;
                            cells[idx] = [line.wrap_s(s_i + along) as f32, across as f32];
                        }
                    }
                }
            }
        }
        let lap_length = line.length as f32;
        // The most `d` can change across one cell (its diagonal, with a margin).
        let jump_limit = (CELL_M * std::f64::consts::SQRT_2 * 1.1) as f32;
        Self {
            origin,
            width,
            height,
            inv_cell: 1.0 / CELL_M,
            lap_length,
            quads: Self::quads(&cells, (width, height), jump_limit, lap_length),
        }
    }

    /// `(s, d)` of a world point, or `None` when it is out of the grid's reach.
    #[inline]
    pub fn lookup(&self, x: f64, y: f64) -> Option<(f32, f32)> {
        let fx = (x - self.origin[0]) * self.inv_cell;
        let fy = (y - self.origin[1]) * self.inv_cell;
        if fx < 0.0 || fy < 0.0 {
            return None;
        }
        let (ix, iy) = (fx as usize, fy as usize);
        if ix + 1 >= self.width || iy + 1 >= self.height {
            return None;
        }
        let (tx, ty) = ((fx - ix as f64) as f32, (fy - iy as f64) as f32);
        let q = self.quads[iy * self.width + ix];
        if q.s[0].is_nan() {
            return None;
        }
        let s = (q.s[0] * (1.0 - tx) + q.s[1] * tx) * (1.0 - ty)
            + (q.s[2] * (1.0 - tx) + q.s[3] * tx) * ty;
        let d = (q.d[0] * (1.0 - tx) + q.d[1] * tx) * (1.0 - ty)
            + (q.d[2] * (1.0 - tx) + q.d[3] * tx) * ty;
        // The unwrapped corners lie within a lap of each other: one step wraps s back.
        let s = if s < 0.0 {
            s + self.lap_length
        } else if s >= self.lap_length {
            s - self.lap_length
        } else {
            s
        };
        Some((s, d))
    }

    /// The four corners of every cell, ready to interpolate (see [`Quad`]).
    fn quads(
        cells: &[[f32; 2]],
        (width, height): (usize, usize),
        jump_limit: f32,
        lap_length: f32,
    ) -> Vec<Quad> {
        let mut quads = vec![Quad::EMPTY; cells.len()];
        for iy in 0..height.saturating_sub(1) {
            for ix in 0..width - 1 {
                let i00 = iy * width + ix;
                let c = [cells[i00], cells[i00 + 1], cells[i00 + width], cells[i00 + width + 1]];
                if c.iter().any(|v| v[1].is_nan()) {
                    continue;
                }
                // `d` changes at most one metre per metre (it is a distance): corners further
                // apart than that straddle a jump from one part of the track to another.
                let (lo, hi) =
                    c.iter().fold((f32::MAX, f32::MIN), |(lo, hi), v| (lo.min(v[1]), hi.max(v[1])));
                if hi - lo > jump_limit {
                    continue;
                }
                // Unwrap s around the start/finish line so the four corners interpolate
                // continuously.
                let base = c[0][0];
                let half = lap_length * 0.5;
                let un = |s: f32| {
                    if s - base > half {
                        s - lap_length
                    } else if base - s > half {
                        s + lap_length
                    } else {
                        s
                    }
                };
                let s = c.map(|v| un(v[0]));
                if s[1..].iter().any(|&v| (v - base).abs() > 2.0 * jump_limit) {
                    continue;
                }
                quads[i00] = Quad { s, d: c.map(|v| v[1]) };
            }
        }
        quads
    }

    /// The lap length the grid was built for.
    pub fn lap_length(&self) -> f32 {
        self.lap_length
    }
}

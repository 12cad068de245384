//! A track's plan view for drawing: the centerline and both edge lines sampled along the lap,
//! the start/finish line, and the lookup from a distance along the lap to the plane. The TUI's
//! map draws it; nothing here knows how.

use super::{Track, TrackPoint};

/// Metres between samples: a 2.5 km lap is 500 points, finer than any terminal draws.
const STEP_M: f64 = 5.0;

/// The plan view of a track, in world metres.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackMap {
    /// The track's name.
    pub name: String,
    /// The lap's length, metres.
    pub length_m: f64,
    /// The centerline, one `(x, y)` every [`STEP_M`] metres from the start/finish line (pairs,
    /// as a plotting canvas takes them).
    pub center: Vec<(f64, f64)>,
    /// The left edge line, sampled with the centerline.
    pub left: Vec<(f64, f64)>,
    /// The right edge line.
    pub right: Vec<(f64, f64)>,
    /// The start/finish line, edge to edge.
    pub start: [[f64; 2]; 2],
    /// The smallest and largest x and y of everything drawn: `[[x0, y0], [x1, y1]]`.
    pub bounds: [[f64; 2]; 2],
}

impl TrackMap {
    /// The plan view of `track`.
    pub fn of(track: &Track) -> Self {
        let length = track.length();
        let n = (length / STEP_M).ceil().max(3.0) as usize;
        let half = track.width / 2.0;
        let at = |s: f64, d: f64| track.line.world(TrackPoint { s, d });
        let sample = |d: f64| -> Vec<(f64, f64)> {
            (0..n)
                .map(|i| {
                    let [x, y] = at(i as f64 * length / n as f64, d);
                    (x, y)
                })
                .collect()
        };
        let (center, left, right) = (sample(0.0), sample(half), sample(-half));
        let mut bounds = [[f64::INFINITY; 2], [f64::NEG_INFINITY; 2]];
        for &(x, y) in left.iter().chain(&right) {
            for (k, v) in [x, y].into_iter().enumerate() {
                bounds[0][k] = bounds[0][k].min(v);
                bounds[1][k] = bounds[1][k].max(v);
            }
        }
        Self {
            name: track.name.clone(),
            length_m: length,
            start: [at(0.0, half), at(0.0, -half)],
            center,
            left,
            right,
            bounds,
        }
    }

    /// The centerline's point at `s` along the lap (linear between samples).
    pub fn point_at(&self, s: f64) -> [f64; 2] {
        let n = self.center.len();
        let u = s.rem_euclid(self.length_m) / self.length_m * n as f64;
        let i = (u.floor() as usize).min(n - 1);
        let ((ax, ay), (bx, by)) = (self.center[i], self.center[(i + 1) % n]);
        let f = u - i as f64;
        [ax + (bx - ax) * f, ay + (by - ay) * f]
    }
}

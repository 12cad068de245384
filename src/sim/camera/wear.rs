//! The road's wear, procedural and seeded: the rubbered wheel tracks of each lane, repair
//! patches and long repaired strips, cracks, skid marks before the turns, faded and broken line
//! paint, and puddles where the rain collects at the edges; and, from [`Verge`], the kerbs and
//! grass beside it. Baked into the ground map.

use super::verge::Verge;
use crate::sim::rng::SplitMix64;
use crate::sim::track::Track;
use crate::sim::world::WorldLook;

/// One cell's surface: asphalt tone (added to its brightness), paint left, puddle depth.
#[derive(Debug, Clone, Copy)]
pub(super) struct Surface {
    pub tone: f32,
    pub paint: f32,
    pub puddle: f32,
}

/// A patch or strip of different asphalt: a rectangle in `(s, d)`.
#[derive(Debug, Clone, Copy)]
struct Patch {
    s0: f32,
    s1: f32,
    d0: f32,
    d1: f32,
    tone: f32,
}

/// A skid mark: a pair of streaks a car's track apart, drifting across the lane.
#[derive(Debug, Clone, Copy)]
struct Skid {
    s0: f32,
    s1: f32,
    d0: f32,
    drift: f32,
    tone: f32,
}

/// Patches, strips and skids filed by stretch of lap, and the wear's amounts.
pub(super) struct Marks {
    patches: Vec<Vec<Patch>>,
    skids: Vec<Vec<Skid>>,
    seed: u64,
    wear: f32,
    line_wear: f32,
    rain: f32,
    half_width: f32,
    lane_centres: Vec<f32>,
    lines: Vec<f32>,
    lap: f32,
    verge: Verge,
}

/// Marks are filed in stretches this long.
const STRETCH_M: f32 = 25.0;

impl Marks {
    pub(super) fn new(track: &Track, look: &WorldLook) -> Self {
        let w = &look.world;
        let wear = w.surface_wear as f32;
        let lap = track.length() as f32;
        let hw = (track.width / 2.0) as f32;
        let stretches = (lap / STRETCH_M).ceil().max(1.0) as usize;
        let mut patches: Vec<Vec<Patch>> = vec![Vec::new(); stretches];
        let mut skids: Vec<Vec<Skid>> = vec![Vec::new(); stretches];
        let mut rng = SplitMix64::new(look.layout_seed ^ 0x57EA_2D0C);
        let file = |list: &mut Vec<Vec<Patch>>, p: Patch| {
            let (a, b) = ((p.s0 / STRETCH_M) as usize, (p.s1 / STRETCH_M) as usize);
            for k in a..=b {
                list[k % stretches].push(p);
            }
        };
        if wear > 0.0 {
            for k in 0..stretches {
                let base = k as f32 * STRETCH_M;
                if rng.next_f64() < 0.45 * f64::from(wear) {
                    let s0 = base + rng.range(0.0, f64::from(STRETCH_M)) as f32;
                    let len = rng.range(2.0, 10.0) as f32;
                    let centre = rng.range(f64::from(-hw + 1.0), f64::from(hw - 1.0)) as f32;
                    let half = rng.range(0.5, 2.0) as f32;
                    let tone = if rng.next_f64() < 0.6 { -0.06 } else { 0.05 };
                    file(
                        &mut patches,
                        Patch { s0, s1: s0 + len, d0: centre - half, d1: centre + half, tone },
                    );
                }
                if rng.next_f64() < 0.12 * f64::from(wear) {
                    let s0 = base + rng.range(0.0, f64::from(STRETCH_M)) as f32;
                    let len = rng.range(30.0, 100.0) as f32;
                    let at = rng.range(f64::from(-hw + 0.5), f64::from(hw - 0.5)) as f32;
                    file(
                        &mut patches,
                        Patch { s0, s1: s0 + len, d0: at - 0.15, d1: at + 0.15, tone: -0.07 },
                    );
                }
            }
            for turn in track.turns() {
                let entry = turn.from as f32;
                for _ in 0..=((3.0 * wear) as usize) {
                    let s0 = (entry - rng.range(10.0, 60.0) as f32).rem_euclid(lap);
                    let len = rng.range(10.0, 30.0) as f32;
                    let skid = Skid {
                        s0,
                        s1: s0 + len,
                        d0: rng.range(f64::from(-hw + 1.5), f64::from(hw - 1.5)) as f32,
                        drift: rng.range(-0.06, 0.06) as f32,
                        tone: -0.16 * wear,
                    };
                    let (a, b) = ((skid.s0 / STRETCH_M) as usize, (skid.s1 / STRETCH_M) as usize);
                    for k in a..=b {
                        skids[k % stretches].push(skid);
                    }
                }
            }
        }
        let lanes = track.lanes;
        let lane_w = 2.0 * hw / lanes as f32;
        Self {
            patches,
            skids,
            seed: look.layout_seed,
            wear,
            line_wear: w.line_wear as f32,
            rain: w.rain as f32,
            half_width: hw,
            lane_centres: (0..lanes).map(|k| track.lane_center(k) as f32).collect(),
            lines: std::iter::once(hw - 0.1)
                .chain((1..lanes).map(|k| hw - lane_w * k as f32))
                .chain(std::iter::once(-hw + 0.1))
                .collect(),
            lap,
            verge: Verge::new(track, look),
        }
    }

    /// The surface at `(s, d)`.
    pub(super) fn at(&self, _track: &Track, s: f32, d: f32) -> Surface {
        let mut out = Surface { tone: 0.0, paint: 1.0, puddle: 0.0 };
        let hw = self.half_width;
        if d.abs() > hw {
            (out.tone, out.paint) = self.verge.at(self.lap, s, d, d.abs() - hw);
            return out;
        }
        let stretches = self.patches.len();
        let k = ((s / STRETCH_M) as usize) % stretches;
        if self.wear > 0.0 {
            // The rubbered wheel tracks, a car's track (1.6 m) apart in each lane.
            let mut groove = 0.0;
            for c in &self.lane_centres {
                for wheel in [c - 0.8, c + 0.8] {
                    groove += bump((d - wheel) / 0.6);
                }
            }
            let along = 0.7 + 0.3 * noise1(self.seed, s / 20.0);
            out.tone -= 0.05 * self.wear * groove * along;
            for p in &self.patches[k] {
                let inside = soft_box(s, p.s0, p.s1, 0.15).min(soft_box(d, p.d0, p.d1, 0.1));
                out.tone += p.tone * inside;
            }
            for m in &self.skids[k] {
                let t = s - m.s0;
                if (0.0..m.s1 - m.s0).contains(&t) {
                    let centre = m.d0 + m.drift * t;
                    let fade = (1.0 - t / (m.s1 - m.s0)).sqrt();
                    for wheel in [centre - 0.8, centre + 0.8] {
                        out.tone += m.tone * fade * bump((d - wheel) / 0.25);
                    }
                }
            }
            // Cracks: where a smooth field crosses zero, in the worn stretches.
            let field = noise2(self.seed ^ 0xC4AC, s / 1.6, d / 1.6);
            let worn = noise1(self.seed ^ 0x3A, s / 40.0) + self.wear - 0.4;
            if worn > 0.0 {
                out.tone -= 0.12 * worn.min(1.0) * (1.0 - field.abs() / 0.08).max(0.0);
            }
        }
        if self.line_wear > 0.0 {
            let (line, _) = self
                .lines
                .iter()
                .enumerate()
                .map(|(i, at)| (i, (d - at).abs()))
                .fold((0, f32::MAX), |a, b| if b.1 < a.1 { b } else { a });
            let offset = line as f32 * 17.3;
            let broad = noise1(self.seed ^ 0x11, s / 4.0 + offset);
            let fine = noise1(self.seed ^ 0x12, s / 0.7 + offset);
            let lost = self.line_wear * (0.55 + 0.45 * broad + 0.25 * fine) * 1.3;
            out.paint = (1.0 - lost).clamp(0.0, 1.0);
        }
        if self.rain > 0.0 {
            // Water stands where the camber takes it: towards the edges.
            let n = 0.5 + 0.5 * noise2(self.seed ^ 0x9D, s / 5.0, d / 2.5);
            let edge = 0.6 + 0.4 * (d.abs() / hw).min(1.0);
            let threshold = 0.75 - 0.35 * self.rain;
            out.puddle = ((n * edge - threshold) / 0.08).clamp(0.0, 1.0);
        }
        out
    }
}

/// A smooth bump: 1 at 0, falling to 0 at -1 and 1 (and 0 beyond).
#[inline]
fn bump(x: f32) -> f32 {
    let t = (1.0 - x * x).max(0.0);
    t * t
}

/// 1 inside `[a, b]`, fading to 0 over `soft` either side.
fn soft_box(x: f32, a: f32, b: f32, soft: f32) -> f32 {
    ((x - a) / soft + 0.5).clamp(0.0, 1.0).min(((b - x) / soft + 0.5).clamp(0.0, 1.0))
}

fn hash(seed: u64, i: i64, j: i64) -> f32 {
    let mut z = seed
        ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (j as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
}

fn smooth(t: f32) -> f32 {
    t * t * (3.0 - 2.0 * t)
}

/// Smooth value noise in `[-1, 1]`, one cell per unit.
pub(super) fn noise1(seed: u64, x: f32) -> f32 {
    let i = x.floor();
    let t = smooth(x - i);
    let a = hash(seed, i as i64, 0);
    let b = hash(seed, i as i64 + 1, 0);
    a + (b - a) * t
}

/// Smooth value noise in `[-1, 1]` on the plane.
pub(super) fn noise2(seed: u64, x: f32, y: f32) -> f32 {
    let (i, j) = (x.floor(), y.floor());
    let (tx, ty) = (smooth(x - i), smooth(y - j));
    let (i, j) = (i as i64, j as i64);
    let top = hash(seed, i, j) + (hash(seed, i + 1, j) - hash(seed, i, j)) * tx;
    let bottom = hash(seed, i, j + 1) + (hash(seed, i + 1, j + 1) - hash(seed, i, j + 1)) * tx;
    top + (bottom - top) * ty
}

/// The height of the walls at `s` (the tallest of those there, at least a metre).
pub(super) fn wall_height(track: &Track, s: f64) -> f32 {
    track.walls.iter().filter(|w| w.range.contains(s)).map(|w| w.height).fold(1.0, f64::max) as f32
}

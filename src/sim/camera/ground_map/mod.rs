//! The ground map: what lies on the ground along the lap, baked once per track and look on a
//! grid in track coordinates `(s, d)` and mip-mapped like the textures, so the far field reads
//! pre-averaged cells and neither shadow edges nor worn paint shimmer as the car moves.
//!
//! Each cell holds four bytes: the share of the sun that objects and walls block there, the
//! surface's tone (on the asphalt patches, cracks, tyre marks and the rubbered wheel tracks;
//! rubber on the kerbs; mowing stripes on the grass), how much of its own colour is left (line
//! paint, kerb paint, green grass), and how deep a puddle stands. A bake takes tens of milliseconds; the
//! maps are shared between renderers through a cache of the ones alive.

#[cfg(target_arch = "x86_64")]
mod avx2;

use std::sync::{Arc, Mutex, Weak};

use super::shadows::{Across, Shadows};
use super::wear::Marks;
use crate::sim::track::Track;
use crate::sim::world::WorldLook;

/// Cell length along the lap, and across it, metres.
const S_CELL_M: f32 = 0.5;
const D_CELL_M: f32 = 0.25;
/// The map reaches this far beyond the run-off.
const MARGIN_M: f32 = 2.0;

/// One ground sample: blocked sun, surface tone, colour left, puddle depth (laid out as four
/// f32s in this order, which the ground painter's vector pass reads).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub(super) struct GroundSample {
    pub shadow: f32,
    pub tone: f32,
    pub paint: f32,
    pub puddle: f32,
}

impl GroundSample {
    /// Nothing on the ground: what the plain look samples.
    pub const NONE: Self = Self { shadow: 0.0, tone: 0.0, paint: 1.0, puddle: 0.0 };
}

/// The baked map.
#[derive(Debug)]
pub(super) struct GroundMap {
    d_min: f32,
    levels: Vec<Level>,
}

#[derive(Debug)]
struct Level {
    rows: usize,
    cols: usize,
    s_cell: f32,
    d_cell: f32,
    /// Cells per metre, along and across.
    per_s: f32,
    per_d: f32,
    cells: Vec<[u8; 4]>,
}

type CacheEntry = (u64, Weak<GroundMap>);
static CACHE: Mutex<Vec<CacheEntry>> = Mutex::new(Vec::new());

impl GroundMap {
    /// The map of `look` on `track`, baked unless a live renderer holds it already.
    pub(super) fn for_look(track: &Track, look: &WorldLook) -> Arc<Self> {
        let key = track_key(track) ^ look.key.rotate_left(29);
        let mut cache = CACHE.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        cache.retain(|(_, map)| map.strong_count() > 0);
        if let Some(map) = cache.iter().find(|(k, _)| *k == key).and_then(|(_, m)| m.upgrade()) {
            return map;
        }
        let map = Arc::new(Self::bake(track, look));
        cache.push((key, Arc::downgrade(&map)));
        map
    }

    fn bake(track: &Track, look: &WorldLook) -> Self {
        let lap_m = track.length() as f32;
        let half_span = (track.width / 2.0 + track.runoff) as f32 + MARGIN_M;
        let rows = (lap_m / S_CELL_M).ceil() as usize;
        let cols = (2.0 * half_span / D_CELL_M).ceil() as usize;
        let shadows = Shadows::new(track, look);
        let marks = Marks::new(track, look);
        let mut cells = vec![[0u8; 4]; rows * cols];
        let bake_row = |(row, out): (usize, &mut [[u8; 4]])| {
            let s = (row as f32 + 0.5) * S_CELL_M;
            let across = Across::at(track, s);
            for (col, cell) in out.iter_mut().enumerate() {
                let d = -half_span + (col as f32 + 0.5) * D_CELL_M;
                let shadow = shadows.at(track, &across, s, d);
                let surface = marks.at(track, s, d);
                *cell = [
                    to_u8(shadow),
                    to_u8(0.5 + surface.tone * 2.0),
                    to_u8(surface.paint),
                    to_u8(surface.puddle),
                ];
            }
        };
        if crate::threads::cores() < 2 {
            cells.chunks_mut(cols).enumerate().for_each(bake_row);
        } else {
            use rayon::prelude::*;
            cells.par_chunks_mut(cols).enumerate().for_each(bake_row);
        }
        let mut levels = vec![Level::new(rows, cols, S_CELL_M, D_CELL_M, cells)];
        while levels.len() < 6 {
            let prev = levels.last().expect("one level at least");
            if prev.rows < 4 || prev.cols < 4 {
                break;
            }
            levels.push(prev.halved());
        }
        Self { d_min: -half_span, levels }
    }

    /// The level whose cells are about `footprint_m` across.
    pub(super) fn level_for(&self, footprint_m: f32) -> usize {
        let ratio = (footprint_m / D_CELL_M).max(1.0);
        (ratio.log2() as usize).min(self.levels.len() - 1)
    }

    /// The ground at `(s, d)` on level `level`, interpolated between the four nearest cells.
    #[inline]
    pub(super) fn sample(&self, s: f32, d: f32, level: usize) -> GroundSample {
        let l = &self.levels[level];
        let x = (d - self.d_min) * l.per_d - 0.5;
        if x < 0.0 || x >= (l.cols - 1) as f32 {
            return GroundSample::NONE;
        }
        // Pixel centres lie within a cell of the lap: wrap with a comparison, not a division.
        let mut y = s * l.per_s - 0.5;
        let rows = l.rows as f32;
        if y < 0.0 {
            y += rows;
        } else if y >= rows {
            y -= rows;
        }
        let (xi, yi) = (x as usize, (y as usize).min(l.rows - 1));
        let (fx, fy) = (x - xi as f32, y - yi as f32);
        let r0 = yi * l.cols;
        let r1 = if yi + 1 == l.rows { 0 } else { r0 + l.cols };
        // All four channels at once, in 16-bit lanes of one integer, weights in 1/256ths.
        let lane = |c: [u8; 4]| {
            u64::from(c[0]) | u64::from(c[1]) << 16 | u64::from(c[2]) << 32 | u64::from(c[3]) << 48
        };
        let (wx, wy) = ((fx * 256.0) as u64, (fy * 256.0) as u64);
        let mix = |a: u64, b: u64, w: u64| ((a * (256 - w) + b * w) >> 8) & 0x00FF_00FF_00FF_00FF;
        let top = mix(lane(l.cells[r0 + xi]), lane(l.cells[r0 + xi + 1]), wx);
        let bottom = mix(lane(l.cells[r1 + xi]), lane(l.cells[r1 + xi + 1]), wx);
        let v = mix(top, bottom, wy);
        let at = |k: u32| ((v >> (16 * k)) & 0xFF) as f32 * (1.0 / 255.0);
        GroundSample { shadow: at(0), tone: (at(1) - 0.5) * 0.5, paint: at(2), puddle: at(3) }
    }
}

/// Where a row's pixels read the ground map: per pixel its `s` along the lap and `d` across,
/// and whether the pixel lies on the field at all (off it, the map says nothing).
#[derive(Debug, Default)]
pub(super) struct MapRow {
    pub s: Vec<f32>,
    pub d: Vec<f32>,
    pub on_field: Vec<bool>,
}

impl GroundMap {
    /// [`Self::sample`] at each pixel of `row` that is on the field, [`GroundSample::NONE`]
    /// elsewhere, into `out` (one sample a pixel): eight pixels at a time where the CPU has
    /// AVX2, the same samples either way.
    ///
    /// # Panics
    /// If `row`'s three lists and `out` differ in length, or `level` is not a level.
    pub(super) fn sample_row(&self, row: &MapRow, level: usize, out: &mut [GroundSample]) {
        let n = out.len();
        assert!(row.s.len() == n && row.d.len() == n && row.on_field.len() == n, "one per pixel");
        #[cfg(target_arch = "x86_64")]
        let done = avx2::sample_row(self, row, level, out);
        #[cfg(not(target_arch = "x86_64"))]
        let done = 0;
        for (k, slot) in out.iter_mut().enumerate().skip(done) {
            *slot = if row.on_field[k] {
                self.sample(row.s[k], row.d[k], level)
            } else {
                GroundSample::NONE
            };
        }
    }
}

impl Level {
    fn new(rows: usize, cols: usize, s_cell: f32, d_cell: f32, cells: Vec<[u8; 4]>) -> Self {
        Self { rows, cols, s_cell, d_cell, per_s: 1.0 / s_cell, per_d: 1.0 / d_cell, cells }
    }

    /// Half the resolution both ways: each cell the mean of four.
    fn halved(&self) -> Self {
        let (rows, cols) = (self.rows / 2, self.cols / 2);
        let mut cells = vec![[0u8; 4]; rows * cols];
        for r in 0..rows {
            for c in 0..cols {
                let at = |dr: usize, dc: usize| self.cells[(2 * r + dr) * self.cols + 2 * c + dc];
                let quad = [at(0, 0), at(0, 1), at(1, 0), at(1, 1)];
                for k in 0..4 {
                    let sum: u32 = quad.iter().map(|q| u32::from(q[k])).sum();
                    cells[r * cols + c][k] = ((sum + 2) / 4) as u8;
                }
            }
        }
        Self::new(rows, cols, self.s_cell * 2.0, self.d_cell * 2.0, cells)
    }
}

fn to_u8(v: f32) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u8
}

/// Tells one track from another for the cache (two tracks alike in all of these bake alike).
pub(super) fn track_key(track: &Track) -> u64 {
    let mut h = 0x9E37_79B9_7F4A_7C15u64;
    for b in track.name.bytes() {
        h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
    }
    for v in [track.length(), track.width, track.runoff] {
        h = (h ^ v.to_bits()).wrapping_mul(0x0100_0000_01b3).rotate_left(7);
    }
    (h ^ (track.objects.len() as u64) << 32) ^ track.walls.len() as u64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::world::World;

    #[test]
    fn a_row_read_at_once_gives_each_pixel_its_own_sample() {
        let track = Track::builtin("lake").unwrap();
        let world = World::from_toml(
            "light = \"sun\"\nshadows = 1\nsurface_wear = 1\nline_wear = 0.7\nrain = 0.8\nseed = 3\n",
            "t",
        )
        .unwrap();
        if std::env::var_os("CI").is_some() {
            // Else this would compare the scalar sample with itself.
            assert!(std::arch::is_x86_feature_detected!("avx2"), "CI runs on CPUs with AVX2");
        }
        let map = GroundMap::bake(&track, &world.look(0));
        let lap = track.length() as f32;
        let mut rng = crate::sim::rng::SplitMix64::new(0x9e37_79b9_7f4a_7c15);
        let mut next = || rng.next_f64() as f32;
        // 43 pixels: five groups of eight and a tail the scalar sample takes.
        for level in 0..map.levels.len() {
            for _ in 0..200 {
                let mut row = MapRow::default();
                for k in 0..43 {
                    row.s.push(match k {
                        0 => 0.0,
                        1 => lap.next_down(),
                        2 => -0.2,
                        3 => lap + 0.1,
                        _ => next() * lap,
                    });
                    row.d.push(match k {
                        4 => map.d_min,
                        5 => -map.d_min,
                        6 => f32::NAN,
                        _ => (next() - 0.5) * 2.4 * -map.d_min,
                    });
                    row.on_field.push(next() > 0.1);
                }
                let mut out = vec![GroundSample::NONE; 43];
                map.sample_row(&row, level, &mut out);
                for (k, got) in out.iter().enumerate() {
                    let want = if row.on_field[k] {
                        map.sample(row.s[k], row.d[k], level)
                    } else {
                        GroundSample::NONE
                    };
                    let bits =
                        |g: &GroundSample| [g.shadow, g.tone, g.paint, g.puddle].map(f32::to_bits);
                    assert_eq!(bits(got), bits(&want), "level {level}, pixel {k}: {row:?}");
                }
            }
        }
    }

    #[test]
    fn trees_cast_shadows_on_the_road_and_beside_it() {
        let track = Track::builtin("lake").unwrap();
        let world = World::from_toml(
            "light = \"sun\"\nsun_elevation_deg = 18\nshadows = 1\nseed = 1\n",
            "t",
        )
        .unwrap();
        let map = GroundMap::bake(&track, &world.look(0));
        let l = &map.levels[0];
        let shaded = l.cells.iter().filter(|c| c[0] > 128).count();
        let casters: usize = Shadows::new(&track, &world.look(0)).casters();
        let hw = (track.width / 2.0) as f32;
        let on_road = (0..l.rows * l.cols)
            .filter(|i| {
                let d = map.d_min + (i % l.cols) as f32 * D_CELL_M;
                d.abs() < hw && l.cells[*i][0] > 128
            })
            .count();
        assert!(
            shaded > 1000 && on_road > 500,
            "{shaded} shaded cells of {}, {on_road} on the road; {casters} casters of {}",
            l.cells.len(),
            track.objects.len()
        );
    }
}

//! Roadside objects: trees, billboards and distance boards placed beside the track from the
//! track file's scenery hints, deterministically from its seed.

use super::spec::ScenerySpec;
use super::{ObjectKind, SceneryObject, SideSign, Track, TrackPoint};
use crate::sim::rng::SplitMix64;

/// Places trees, billboards and distance boards beyond the run-off (and walls), deterministically.
pub(super) fn place(track: &Track, spec: &ScenerySpec) -> Vec<SceneryObject> {
    let mut rng = SplitMix64::new(spec.seed);
    let mut out = Vec::new();
    let length = track.length();
    let clear = |s: f64, side: SideSign| {
        let wall = track.wall_at(s, side).unwrap_or(0.0);
        (track.width / 2.0 + track.curb_width + 2.0).max(wall + 1.5)
    };
    let mut place = |rng: &mut SplitMix64,
                     kind: ObjectKind,
                     s: f64,
                     side: SideSign,
                     extra: f64,
                     size: [f64; 2]| {
        let d = side * (clear(s, side) + extra);
        let position = track.line.world(TrackPoint { s, d });
        // Objects must not stand on another part of the track (hairpins, infields).
        let near = track.line.project(position);
        if near.d.abs() < track.width / 2.0 + track.curb_width + 1.5 {
            return;
        }
        let in_water = track.water.iter().any(|(ws, r)| *ws == side && r.contains(s));
        if in_water && kind == ObjectKind::Tree {
            return;
        }
        out.push(SceneryObject { kind, position, size, tint: rng.next_f64() });
    };
    let trees = (length / 1000.0 * spec.trees_per_km).round() as usize;
    for _ in 0..trees {
        let s = rng.next_f64() * length;
        let side = if rng.next_f64() < 0.5 { 1.0 } else { -1.0 };
        let extra = 2.0 + rng.next_f64() * 25.0;
        let h = 5.0 + rng.next_f64() * 7.0;
        place(&mut rng, ObjectKind::Tree, s, side, extra, [h * 0.45, h]);
    }
    let boards = (length / 1000.0 * spec.billboards_per_km).round() as usize;
    for _ in 0..boards {
        let s = rng.next_f64() * length;
        let side = if rng.next_f64() < 0.5 { 1.0 } else { -1.0 };
        let extra = 3.0 + rng.next_f64() * 4.0;
        place(&mut rng, ObjectKind::Billboard, s, side, extra, [8.0, 5.0]);
    }
    if spec.markers_every_m > 0.0 {
        let mut s = spec.markers_every_m;
        while s < length {
            place(&mut rng, ObjectKind::Marker, s, -1.0, 0.5, [1.0, 1.6]);
            s += spec.markers_every_m;
        }
    }
    out
}

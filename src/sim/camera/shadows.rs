//! What blocks the sun, for the ground map: the trees, billboards and distance boards of the
//! track (their parts as the renderer draws them) and its walls, each with a soft edge that
//! widens with the distance to what casts it.

use super::wear;
use crate::sim::track::{ObjectKind, SceneryObject, Track, TrackPoint};
use crate::sim::world::WorldLook;

/// Shadows longer than this are cut off (a 12 m tree at 8 degrees of sun).
const MAX_SHADOW_M: f32 = 85.0;
/// Objects are filed in buckets this long along the lap.
const BUCKET_M: f32 = 8.0;

/// The shadow casters near each stretch of lap, and the sun.
pub(super) struct Shadows {
    /// Objects by the bucket of their lap position.
    buckets: Vec<Vec<Caster>>,
    sun_h: [f32; 2],
    tan_elevation: f32,
    /// How far a shadow can reach along the lap, in buckets.
    reach: usize,
    active: bool,
}

/// One object, as the sun sees it: a foot, an axis across the road and its parts.
struct Caster {
    foot: [f32; 2],
    across: [f32; 2],
    kind: ObjectKind,
    size: [f32; 2],
}

impl Shadows {
    pub(super) fn new(track: &Track, look: &WorldLook) -> Self {
        let w = &look.world;
        let active = w.light == crate::sim::world::LightModel::Sun && w.shadows > 0.0;
        let elevation = (w.sun_elevation_deg as f32).to_radians();
        let azimuth = (w.sun_azimuth_deg as f32).to_radians();
        let lap = track.length() as f32;
        let count = (lap / BUCKET_M).ceil().max(1.0) as usize;
        let mut buckets: Vec<Vec<Caster>> = (0..count).map(|_| Vec::new()).collect();
        if active {
            let field = track.field();
            for o in &track.objects {
                if let Some((s, _)) = field.lookup(o.position[0], o.position[1]) {
                    let heading = track.line.heading_at(f64::from(s)) as f32;
                    let bucket = ((s / BUCKET_M) as usize).min(count - 1);
                    buckets[bucket].push(Caster::of(o, heading));
                }
            }
        }
        let tallest = track.objects.iter().map(|o| o.size[1] as f32).fold(0.0, f32::max);
        let wall = track.walls.iter().map(|w| w.height as f32).fold(0.0, f32::max);
        let tan_elevation = elevation.tan();
        let length = (tallest.max(wall) / tan_elevation).min(MAX_SHADOW_M);
        Self {
            buckets,
            sun_h: [azimuth.cos(), azimuth.sin()],
            tan_elevation,
            reach: ((length + 6.0) / BUCKET_M).ceil() as usize + 1,
            active,
        }
    }

    /// How many objects cast shadows.
    #[cfg(test)]
    pub(super) fn casters(&self) -> usize {
        self.buckets.iter().map(Vec::len).sum()
    }

    /// The share of the sun blocked at `(s, d)`; `across` is the line across the road at `s`.
    pub(super) fn at(&self, track: &Track, across: &Across, s: f32, d: f32) -> f32 {
        if !self.active {
            return 0.0;
        }
        let p = [across.centre[0] + across.left[0] * d, across.centre[1] + across.left[1] * d];
        let mut blocked = wall_shadow(track, self, across, s, d);
        let n = self.buckets.len() as i64;
        let here = (s / BUCKET_M) as i64;
        for b in (here - self.reach as i64)..=(here + self.reach as i64) {
            for caster in &self.buckets[b.rem_euclid(n) as usize] {
                blocked = blocked.max(caster.blocks(p, self.sun_h, self.tan_elevation));
                if blocked >= 1.0 {
                    return 1.0;
                }
            }
        }
        blocked
    }
}

impl Caster {
    fn of(o: &SceneryObject, heading: f32) -> Self {
        Self {
            foot: [o.position[0] as f32, o.position[1] as f32],
            across: [-heading.sin(), heading.cos()],
            kind: o.kind,
            size: [o.size[0] as f32, o.size[1] as f32],
        }
    }

    /// How much of the sun this object blocks at ground point `p`: its parts are the ones the
    /// renderer draws (trunk and tiers, posts and panel, post and board).
    fn blocks(&self, p: [f32; 2], sun_h: [f32; 2], tan_e: f32) -> f32 {
        let [w, h] = self.size;
        let to = [self.foot[0] - p[0], self.foot[1] - p[1]];
        let along = to[0] * sun_h[0] + to[1] * sun_h[1];
        if along < -w || along * tan_e > h + 1.0 {
            return 0.0;
        }
        let post = |offset: f32, radius: f32, z1: f32| {
            let c = [to[0] + self.across[0] * offset, to[1] + self.across[1] * offset];
            round_part(c, sun_h, tan_e, radius, 0.0, z1)
        };
        match self.kind {
            ObjectKind::Tree => {
                let mut b = post(0.0, 0.175, h * 0.3);
                for tier in 0..4 {
                    let t0 = tier as f32 / 4.0;
                    let z0 = h * (0.25 + 0.75 * t0);
                    let radius = 0.5 * w * (1.0 - 0.8 * t0);
                    b = b.max(round_part(to, sun_h, tan_e, radius, z0, z0 + h * 0.22));
                }
                b
            }
            ObjectKind::Billboard => post(-0.35 * w, 0.125, h * 0.45)
                .max(post(0.35 * w, 0.125, h * 0.45))
                .max(panel(to, self.across, sun_h, tan_e, w, h * 0.45, h)),
            ObjectKind::Marker => {
                post(0.0, 0.06, h * 0.5).max(panel(to, self.across, sun_h, tan_e, w, h * 0.5, h))
            }
        }
    }
}

/// Soft edge of a shadow: penumbra grows with the distance to what casts it (the sun is half
/// a degree across).
#[inline]
fn edge(inside_m: f32, distance_m: f32) -> f32 {
    let soft = 0.08 + 0.009 * distance_m.max(0.0);
    (inside_m / soft + 0.5).clamp(0.0, 1.0)
}

/// A vertical cylinder of `radius` from `z0` to `z1`, centred `to` from the ground point.
fn round_part(to: [f32; 2], sun_h: [f32; 2], tan_e: f32, radius: f32, z0: f32, z1: f32) -> f32 {
    let along = to[0] * sun_h[0] + to[1] * sun_h[1];
    let side = (to[0] * sun_h[1] - to[1] * sun_h[0]).abs();
    let z = along * tan_e;
    edge(radius - side, along) * edge(z - z0, along).min(edge(z1 - z, along))
}

/// A flat panel across the road, `width` wide from `z0` to `z1`, centred `to` away.
fn panel(
    to: [f32; 2],
    across: [f32; 2],
    sun_h: [f32; 2],
    tan_e: f32,
    width: f32,
    z0: f32,
    z1: f32,
) -> f32 {
    // The panel's plane holds `across` and the vertical: the sun's ray from the ground point
    // meets it where its component along the plane's normal reaches the panel's.
    let normal = [across[1], -across[0]];
    let rate = sun_h[0] * normal[0] + sun_h[1] * normal[1];
    if rate.abs() < 1e-3 {
        return 0.0;
    }
    let t = (to[0] * normal[0] + to[1] * normal[1]) / rate;
    if t <= 0.0 {
        return 0.0;
    }
    let hit = [sun_h[0] * t - to[0], sun_h[1] * t - to[1]];
    let lateral = (hit[0] * across[0] + hit[1] * across[1]).abs();
    let z = t * tan_e;
    edge(0.5 * width - lateral, t) * edge(z - z0, t).min(edge(z1 - z, t))
}

/// The line across the road at one lap position: its centre and its unit vectors.
pub(super) struct Across {
    centre: [f32; 2],
    tangent: [f32; 2],
    left: [f32; 2],
}

impl Across {
    pub(super) fn at(track: &Track, s: f32) -> Self {
        let centre = track.line.world(TrackPoint { s: f64::from(s), d: 0.0 });
        let heading = track.line.heading_at(f64::from(s)) as f32;
        Self {
            centre: [centre[0] as f32, centre[1] as f32],
            tangent: [heading.cos(), heading.sin()],
            left: [-heading.sin(), heading.cos()],
        }
    }
}

/// The walls' shadow at `(s, d)`: the ray towards the sun meets a wall face below its top.
fn wall_shadow(track: &Track, sun: &Shadows, across: &Across, s: f32, d: f32) -> f32 {
    if track.walls.is_empty() {
        return 0.0;
    }
    let (tangent, left) = (across.tangent, across.left);
    let towards_left = sun.sun_h[0] * left[0] + sun.sun_h[1] * left[1];
    let ahead = sun.sun_h[0] * tangent[0] + sun.sun_h[1] * tangent[1];
    let mut blocked = 0.0f32;
    for side in [1.0f32, -1.0] {
        let rate = side * towards_left;
        if rate < 1e-3 {
            continue;
        }
        let Some(face) = track.wall_at(f64::from(s), f64::from(side)) else { continue };
        let gap = face as f32 - side * d;
        if gap < 0.0 {
            continue;
        }
        let t = gap / rate;
        if t > MAX_SHADOW_M {
            continue;
        }
        let s_hit = f64::from(s + t * ahead);
        if track.wall_at(s_hit, f64::from(side)).is_none() {
            continue;
        }
        let height = wear::wall_height(track, s_hit);
        blocked = blocked.max(edge(height - t * sun.tan_elevation, t));
    }
    blocked
}

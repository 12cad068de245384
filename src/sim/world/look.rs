//! Drawing a lap's look from a world: the randomised fields, from the seed and the lap.
//!
//! A randomised field is drawn uniformly within half its own value either side (a field at 0
//! stays off, so randomising never adds rain to a dry world); the sun goes anywhere from 8 to
//! 75 degrees up, from any direction; the JPEG quality within 15 below and 10 above its value;
//! and the road's wear gets a new layout. The light model is never randomised.

use super::{Randomise, World};
use crate::sim::rng::SplitMix64;

/// What the renderer paints one lap with: concrete values, nothing left to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldLook {
    /// The drawn fields (`randomise` is `off`, `seed` the layout's seed).
    pub world: World,
    /// Seeds the layout of the road's wear and of the drops on the lens.
    pub layout_seed: u64,
    /// Differs between looks that render differently (for the renderer's caches).
    pub key: u64,
}

impl WorldLook {
    /// The plain look: what a track with no `[world]` shows.
    pub fn plain() -> Self {
        draw(&World::default(), 0)
    }
}

/// The look of lap `lap` of `world`.
pub(super) fn draw(world: &World, lap: u32) -> WorldLook {
    let seed = world.seed_or_default();
    let draw_key = match world.randomise {
        Randomise::Off => None,
        Randomise::Session => Some(0u64),
        Randomise::Lap => Some(u64::from(lap) + 1),
    };
    let mut drawn = World { randomise: Randomise::Off, ..world.clone() };
    let layout_seed = match draw_key {
        None => seed,
        Some(key) => {
            let mut rng = SplitMix64::new(seed ^ key.wrapping_mul(0xD6E8_FEB8_6659_FD93));
            let mut around = |v: f64, lo: f64, hi: f64| (v * rng.range(0.5, 1.5)).clamp(lo, hi);
            drawn.shadows = around(world.shadows, 0.0, 1.0);
            drawn.overcast = around(world.overcast, 0.0, 1.0);
            drawn.visibility_m = around(world.visibility_m, 30.0, 20_000.0);
            drawn.rain = around(world.rain, 0.0, 1.0);
            drawn.surface_wear = around(world.surface_wear, 0.0, 1.0);
            drawn.line_wear = around(world.line_wear, 0.0, 1.0);
            drawn.exposure_drift_stops = around(world.exposure_drift_stops, 0.0, 2.0);
            drawn.white_balance_drift = around(world.white_balance_drift, 0.0, 0.5);
            drawn.sensor_noise = around(world.sensor_noise, 0.0, 0.2);
            drawn.vignette = around(world.vignette, 0.0, 1.0);
            drawn.suspension_pitch_deg = around(world.suspension_pitch_deg, 0.0, 3.0);
            drawn.camera_mismatch = around(world.camera_mismatch, 0.0, 1.0);
            drawn.sun_elevation_deg = rng.range(8.0, 75.0);
            drawn.sun_azimuth_deg = rng.range(0.0, 360.0);
            let q = f64::from(world.jpeg_quality);
            drawn.jpeg_quality = rng.range(q - 15.0, q + 10.0).round().clamp(20.0, 95.0) as u8;
            let layout = rng.next_u64();
            // These draw from a stream of their own, so that a field added here never changes
            // what the fields above draw from a seed, and a recorded seed keeps its look.
            let mut more = SplitMix64::new(layout ^ 0x5EC0_4D57_BEA4_0001);
            let mut around = |v: f64, lo: f64, hi: f64| (v * more.range(0.5, 1.5)).clamp(lo, hi);
            drawn.suspension_roll_deg = around(world.suspension_roll_deg, 0.0, 6.0);
            drawn.shutter_ms = around(world.shutter_ms, 0.0, 40.0);
            drawn.verge_variety = around(world.verge_variety, 0.0, 1.0);
            layout
        }
    };
    drawn.seed = Some(layout_seed);
    let key = drawn.fingerprint();
    WorldLook { world: drawn, layout_seed, key }
}

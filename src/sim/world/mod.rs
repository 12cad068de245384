//! The world the cameras see: light, weather, the wear of the road and the camera's own faults.
//!
//! A [`World`] is what a user asks for: a preset ([`WorldPreset`]) with any field overridden,
//! from a track file's `[world]` section, a world file, or `--world PRESET`. Every field can be
//! randomised per session or per lap from a seed (domain randomisation): [`World::look`] draws
//! the concrete [`WorldLook`] the renderer paints a lap with, and the same world, seed and lap
//! always draw the same look. A recording keeps its world (seed included) in `session.toml`, so
//! it can be rendered again exactly.
//!
//! `clean` is the renderer's plain look (flat light, crisp lines, no camera faults): the
//! default, so that tracks and tests that say nothing about the world see what they always saw.

mod look;
mod spec;

pub use look::WorldLook;
pub use spec::{WorldError, WorldSpec};

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

/// The named starting points of a world.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum WorldPreset {
    /// Flat light, clean asphalt, crisp lines, a perfect camera: the renderer's plain look.
    Clean,
    /// A sunny afternoon on a used track, seen through an ordinary camera.
    Realistic,
    /// Low sun, fog, rain, a worn track and a poor camera.
    Hard,
}

impl WorldPreset {
    /// All presets, in order of difficulty.
    pub const ALL: [Self; 3] = [Self::Clean, Self::Realistic, Self::Hard];

    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Self::Clean => "clean",
            Self::Realistic => "realistic",
            Self::Hard => "hard",
        }
    }

    /// The preset by name.
    pub fn by_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }
}

/// How the scene is lit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LightModel {
    /// Every surface in its own colour, no shading and no shadows.
    Flat,
    /// A sun (direction from `sun_elevation_deg`, `sun_azimuth_deg`) and the sky's diffuse light.
    Sun,
}

/// When the randomised fields are drawn again.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Randomise {
    /// Never: the world is exactly its fields.
    Off,
    /// Once for the whole session, from the seed.
    Session,
    /// Afresh for every lap, from the seed and the lap's number.
    Lap,
}

/// The world, as asked for: every field resolved, validated and ready to draw looks from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct World {
    /// The preset the fields started from.
    pub preset: WorldPreset,
    /// How the scene is lit.
    pub light: LightModel,
    /// The sun's height above the horizon, degrees (2 to 90).
    pub sun_elevation_deg: f64,
    /// The direction the sunlight comes from, degrees counterclockwise from +x (as headings).
    pub sun_azimuth_deg: f64,
    /// How dark cast shadows are, 0 (none) to 1 (only the sky's light reaches them).
    pub shadows: f64,
    /// Cloud cover, 0 (clear) to 1 (overcast: a grey sky, soft shadows, dimmer light).
    pub overcast: f64,
    /// Meteorological visibility, metres: the distance at which fog leaves 5 % contrast.
    pub visibility_m: f64,
    /// Rain, 0 (dry) to 1 (a downpour): a darker wet road, puddles, drops on the lens.
    pub rain: f64,
    /// Patches, cracks, tyre marks and the darker racing groove, 0 (new asphalt) to 1.
    pub surface_wear: f64,
    /// Faded, broken and missing paint on the lane and edge lines, 0 (fresh) to 1.
    pub line_wear: f64,
    /// How varied the verge is: mowing stripes, dry and bare patches, tyre tracks across the
    /// grass, 0 (a uniform lawn) to 1.
    pub verge_variety: f64,
    /// Slow drift of the exposure, stops (amplitude).
    pub exposure_drift_stops: f64,
    /// Slow drift of the white balance, as a fraction of each channel's gain (amplitude).
    pub white_balance_drift: f64,
    /// Sensor noise, standard deviation as a fraction of full scale.
    pub sensor_noise: f64,
    /// Darkening in the image corners, 0 (none) to 1.
    pub vignette: f64,
    /// Pitch of the camera from the suspension, degrees (amplitude, at speed).
    pub suspension_pitch_deg: f64,
    /// Roll of the body, and the camera with it, per g of cornering, degrees (and a quarter of
    /// it from the road at speed).
    pub suspension_roll_deg: f64,
    /// How long the shutter stays open, milliseconds: the picture smears along the way the
    /// ground flows past at speed (0: no motion blur).
    pub shutter_ms: f64,
    /// How different the three cameras are (focal length, mounting angles), 0 (identical) to 1.
    pub camera_mismatch: f64,
    /// JPEG quality of the delivered frames, 20 to 95.
    pub jpeg_quality: u8,
    /// When the randomised fields are drawn again.
    pub randomise: Randomise,
    /// The seed of the draws and of the road's wear layout (none: chosen when a session starts).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
}

impl Default for World {
    fn default() -> Self {
        Self::preset(WorldPreset::Clean)
    }
}

impl World {
    /// A preset's world.
    pub fn preset(preset: WorldPreset) -> Self {
        let clean = Self {
            preset,
            light: LightModel::Flat,
            sun_elevation_deg: 50.0,
            sun_azimuth_deg: 135.0,
            shadows: 0.0,
            overcast: 0.0,
            visibility_m: 1050.0,
            rain: 0.0,
            surface_wear: 0.0,
            line_wear: 0.0,
            verge_variety: 0.0,
            exposure_drift_stops: 0.0,
            white_balance_drift: 0.0,
            sensor_noise: 0.0,
            vignette: 0.0,
            suspension_pitch_deg: 0.0,
            suspension_roll_deg: 0.0,
            shutter_ms: 0.0,
            camera_mismatch: 0.0,
            jpeg_quality: crate::sim::camera::JPEG_QUALITY,
            randomise: Randomise::Off,
            seed: None,
        };
        match preset {
            WorldPreset::Clean => clean,
            WorldPreset::Realistic => Self {
                light: LightModel::Sun,
                sun_elevation_deg: 32.0,
                sun_azimuth_deg: 140.0,
                shadows: 0.85,
                overcast: 0.15,
                visibility_m: 900.0,
                surface_wear: 0.5,
                line_wear: 0.3,
                verge_variety: 0.5,
                exposure_drift_stops: 0.25,
                white_balance_drift: 0.04,
                sensor_noise: 0.012,
                vignette: 0.25,
                suspension_pitch_deg: 0.35,
                suspension_roll_deg: 1.5,
                shutter_ms: 4.0,
                camera_mismatch: 0.5,
                jpeg_quality: 60,
                ..clean
            },
            WorldPreset::Hard => Self {
                light: LightModel::Sun,
                sun_elevation_deg: 14.0,
                sun_azimuth_deg: 200.0,
                shadows: 1.0,
                overcast: 0.35,
                visibility_m: 350.0,
                rain: 0.6,
                surface_wear: 0.9,
                line_wear: 0.7,
                verge_variety: 0.9,
                exposure_drift_stops: 0.5,
                white_balance_drift: 0.08,
                sensor_noise: 0.03,
                vignette: 0.45,
                suspension_pitch_deg: 0.8,
                suspension_roll_deg: 3.0,
                shutter_ms: 12.0,
                camera_mismatch: 1.0,
                jpeg_quality: 45,
                ..clean
            },
        }
    }

    /// Whether this is the plain look (nothing to add to the renderer's own).
    pub fn is_plain(&self) -> bool {
        *self == Self { preset: self.preset, seed: self.seed, ..Self::preset(WorldPreset::Clean) }
    }

    /// The seed the draws use (0 until a session chooses one).
    pub fn seed_or_default(&self) -> u64 {
        self.seed.unwrap_or(0)
    }

    /// The same world with a seed: `chosen()` when it has none and its fields are randomised
    /// (a session picks one and records it).
    #[must_use]
    pub fn seeded(mut self, chosen: impl FnOnce() -> u64) -> Self {
        if self.seed.is_none() && self.randomise != Randomise::Off {
            self.seed = Some(chosen());
        }
        self
    }

    /// What the renderer paints lap `lap` (0-based) with.
    pub fn look(&self, lap: u32) -> WorldLook {
        look::draw(self, lap)
    }

    /// A number that differs between worlds that look different (for caches).
    pub fn fingerprint(&self) -> u64 {
        let mut h = 0xcbf2_9ce4_8422_2325u64;
        let mut mix = |bits: u64| {
            h ^= bits;
            h = h.wrapping_mul(0x0100_0000_01b3).rotate_left(17);
        };
        mix(self.light as u64);
        for v in [
            self.sun_elevation_deg,
            self.sun_azimuth_deg,
            self.shadows,
            self.overcast,
            self.visibility_m,
            self.rain,
            self.surface_wear,
            self.line_wear,
            self.exposure_drift_stops,
            self.white_balance_drift,
            self.sensor_noise,
            self.vignette,
            self.suspension_pitch_deg,
            self.camera_mismatch,
            self.suspension_roll_deg,
            self.shutter_ms,
            self.verge_variety,
        ] {
            mix(v.to_bits());
        }
        mix(u64::from(self.jpeg_quality));
        mix(self.randomise as u64);
        mix(self.seed.map_or(u64::MAX, |s| s));
        h
    }

    /// One line for humans: the preset and what differs from it.
    pub fn describe(&self) -> String {
        let base = Self { seed: self.seed, ..Self::preset(self.preset) };
        let mut out = self.preset.name().to_owned();
        if *self != base {
            out.push_str(" (changed)");
        }
        match (self.randomise, self.seed) {
            (Randomise::Off, _) => {}
            (r, seed) => {
                let every = if r == Randomise::Lap { "lap" } else { "session" };
                let _ = write!(out, ", randomised every {every}");
                if let Some(seed) = seed {
                    let _ = write!(out, " from seed {seed}");
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests;

//! The `[world]` section of a track file, a world file, and `--world`: a preset and the fields
//! that override it, validated into a [`World`] with errors that name the field.
//!
//! ```toml
//! [world]
//! preset = "realistic"      # clean (the default) | realistic | hard; the fields below override it
//! light = "sun"             # flat | sun
//! sun_elevation_deg = 25
//! sun_azimuth_deg = 300     # where the light comes from, counterclockwise from +x
//! shadows = 0.9             # 0 none .. 1 only skylight in the shadow
//! overcast = 0.2
//! visibility_m = 600
//! rain = 0.0
//! surface_wear = 0.6
//! line_wear = 0.4
//! verge_variety = 0.5       # mowing stripes, dry and bare patches on the grass
//! exposure_drift_stops = 0.3
//! white_balance_drift = 0.05
//! sensor_noise = 0.015
//! vignette = 0.3
//! suspension_pitch_deg = 0.4
//! suspension_roll_deg = 1.5 # body roll per g of cornering
//! shutter_ms = 4            # motion blur at speed; 0 is none
//! camera_mismatch = 0.5
//! jpeg_quality = 60
//! randomise = "lap"         # off | session | lap
//! seed = 7                  # omitted: chosen when a session starts, and recorded
//! ```

use std::path::Path;

use serde::Deserialize;

use super::{LightModel, Randomise, World, WorldPreset};

/// A world as written: a preset and overrides.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct WorldSpec {
    pub preset: Option<WorldPreset>,
    pub light: Option<LightModel>,
    pub sun_elevation_deg: Option<f64>,
    pub sun_azimuth_deg: Option<f64>,
    pub shadows: Option<f64>,
    pub overcast: Option<f64>,
    pub visibility_m: Option<f64>,
    pub rain: Option<f64>,
    pub surface_wear: Option<f64>,
    pub line_wear: Option<f64>,
    pub verge_variety: Option<f64>,
    pub exposure_drift_stops: Option<f64>,
    pub white_balance_drift: Option<f64>,
    pub sensor_noise: Option<f64>,
    pub vignette: Option<f64>,
    pub suspension_pitch_deg: Option<f64>,
    pub suspension_roll_deg: Option<f64>,
    pub shutter_ms: Option<f64>,
    pub camera_mismatch: Option<f64>,
    pub jpeg_quality: Option<u8>,
    pub randomise: Option<Randomise>,
    pub seed: Option<u64>,
}

/// Why a world could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WorldError {
    /// A field's value is out of its range.
    #[error("{origin}: world field `{field}` is {value}; it must be {range}")]
    OutOfRange {
        /// The file or flag.
        origin: String,
        /// The field.
        field: &'static str,
        /// Its value.
        value: String,
        /// What it may be.
        range: &'static str,
    },
    /// A world file could not be read or parsed.
    #[error("{origin}: {message}")]
    File {
        /// The file.
        origin: String,
        /// What went wrong.
        message: String,
    },
    /// `--world` named neither a preset nor a file.
    #[error("unknown world {0:?}: not a preset (clean, realistic, hard) and no such file")]
    Unknown(String),
}

impl WorldSpec {
    /// The world it describes; `origin` names the file or flag in errors.
    pub fn resolve(&self, origin: &str) -> Result<World, WorldError> {
        let base = World::preset(self.preset.unwrap_or(WorldPreset::Clean));
        let unit = |field: &'static str, v: Option<f64>, dflt: f64| -> Result<f64, WorldError> {
            check(origin, field, v.unwrap_or(dflt), 0.0, 1.0, "between 0 and 1")
        };
        Ok(World {
            preset: base.preset,
            light: self.light.unwrap_or(base.light),
            sun_elevation_deg: check(
                origin,
                "sun_elevation_deg",
                self.sun_elevation_deg.unwrap_or(base.sun_elevation_deg),
                2.0,
                90.0,
                "between 2 and 90 degrees",
            )?,
            sun_azimuth_deg: check(
                origin,
                "sun_azimuth_deg",
                self.sun_azimuth_deg.unwrap_or(base.sun_azimuth_deg),
                -360.0,
                360.0,
                "between -360 and 360 degrees",
            )?,
            shadows: unit("shadows", self.shadows, base.shadows)?,
            overcast: unit("overcast", self.overcast, base.overcast)?,
            visibility_m: check(
                origin,
                "visibility_m",
                self.visibility_m.unwrap_or(base.visibility_m),
                30.0,
                20_000.0,
                "between 30 and 20000 metres",
            )?,
            rain: unit("rain", self.rain, base.rain)?,
            surface_wear: unit("surface_wear", self.surface_wear, base.surface_wear)?,
            line_wear: unit("line_wear", self.line_wear, base.line_wear)?,
            verge_variety: unit("verge_variety", self.verge_variety, base.verge_variety)?,
            exposure_drift_stops: check(
                origin,
                "exposure_drift_stops",
                self.exposure_drift_stops.unwrap_or(base.exposure_drift_stops),
                0.0,
                2.0,
                "between 0 and 2 stops",
            )?,
            white_balance_drift: check(
                origin,
                "white_balance_drift",
                self.white_balance_drift.unwrap_or(base.white_balance_drift),
                0.0,
                0.5,
                "between 0 and 0.5",
            )?,
            sensor_noise: check(
                origin,
                "sensor_noise",
                self.sensor_noise.unwrap_or(base.sensor_noise),
                0.0,
                0.2,
                "between 0 and 0.2",
            )?,
            vignette: unit("vignette", self.vignette, base.vignette)?,
            suspension_pitch_deg: check(
                origin,
                "suspension_pitch_deg",
                self.suspension_pitch_deg.unwrap_or(base.suspension_pitch_deg),
                0.0,
                3.0,
                "between 0 and 3 degrees",
            )?,
            suspension_roll_deg: check(
                origin,
                "suspension_roll_deg",
                self.suspension_roll_deg.unwrap_or(base.suspension_roll_deg),
                0.0,
                6.0,
                "between 0 and 6 degrees",
            )?,
            shutter_ms: check(
                origin,
                "shutter_ms",
                self.shutter_ms.unwrap_or(base.shutter_ms),
                0.0,
                40.0,
                "between 0 and 40 milliseconds",
            )?,
            camera_mismatch: unit("camera_mismatch", self.camera_mismatch, base.camera_mismatch)?,
            jpeg_quality: {
                let q = self.jpeg_quality.unwrap_or(base.jpeg_quality);
                check(origin, "jpeg_quality", f64::from(q), 20.0, 95.0, "between 20 and 95")?;
                q
            },
            randomise: self.randomise.unwrap_or(base.randomise),
            seed: self.seed,
        })
    }
}

fn check(
    origin: &str,
    field: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    range: &'static str,
) -> Result<f64, WorldError> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(value)
    } else {
        Err(WorldError::OutOfRange {
            origin: origin.to_owned(),
            field,
            value: value.to_string(),
            range,
        })
    }
}

/// Largest world file read, bytes (a world is a screenful of fields).
const MAX_WORLD_FILE_BYTES: u64 = 64 * 1024;

impl World {
    /// `--world`: a preset's name, or a world file (the `[world]` fields at its top level, or a
    /// track file's `[world]` section).
    pub fn choose(name_or_path: &str) -> Result<Self, WorldError> {
        if let Some(preset) = WorldPreset::by_name(name_or_path) {
            return Ok(Self::preset(preset));
        }
        let path = Path::new(name_or_path);
        if !path.is_file() {
            return Err(WorldError::Unknown(name_or_path.to_owned()));
        }
        let origin = path.display().to_string();
        let file = |message: String| WorldError::File { origin: origin.clone(), message };
        let size = std::fs::metadata(path).map_err(|e| file(e.to_string()))?.len();
        if size > MAX_WORLD_FILE_BYTES {
            return Err(file(format!("is {size} bytes; a world file is at most 64 KiB")));
        }
        let text = std::fs::read_to_string(path).map_err(|e| file(e.to_string()))?;
        Self::from_toml(&text, &origin)
    }

    /// A world file's text: the fields at the top level, or under `[world]`.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, WorldError> {
        let file = |message: String| WorldError::File { origin: origin.to_owned(), message };
        let table: toml::Table = toml::from_str(text).map_err(|e| file(e.to_string()))?;
        let fields = match table.get("world") {
            Some(toml::Value::Table(world)) => world.clone(),
            _ => table,
        };
        let spec: WorldSpec = toml::Value::Table(fields)
            .try_into()
            .map_err(|e: toml::de::Error| file(e.to_string()))?;
        spec.resolve(origin)
    }
}

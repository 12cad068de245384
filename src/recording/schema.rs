//! The records of a session folder as serde structs, so that writer, reader and round-trip
//! tests share one definition of each format:
//! - [`SessionInfo`]: `session.toml`, written once when a recording starts;
//! - [`FrameRecord`]: one row of the `frames.csv` sidecar (it has a header; columns may be
//!   added at the end in later versions, and readers ignore columns they do not know);
//! - [`LogRow`]: one row of `driving_log.csv` in the exact Udacity layout (no header, no
//!   quoting, LF line ends, paths `IMG/<name>` relative to the folder).

use serde::{Deserialize, Serialize};

use crate::sim::Controls;

/// Who was driving when a frame was taken.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControlMode {
    /// The expert drove.
    #[default]
    Manual,
    /// The model drove.
    Autonomous,
    /// The model was driving and the expert took over.
    Intervention,
    /// DAgger: the model (or, by the mixing draw, the expert) drove while the expert labelled
    /// the frame; the label in `driving_log.csv` is the expert's command.
    Dagger,
}

impl ControlMode {
    /// The lowercase name used in files.
    pub fn name(self) -> &'static str {
        match self {
            Self::Manual => "manual",
            Self::Autonomous => "autonomous",
            Self::Intervention => "intervention",
            Self::Dagger => "dagger",
        }
    }
}

/// `session.toml`: what was recorded, with what, and when.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SessionInfo {
    /// The pitwall version that started the recording.
    pub pitwall_version: String,
    /// `builtin` or `udacity`.
    pub simulator: String,
    /// Track name (built-in sim), when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub track: Option<String>,
    /// The simulator's speed cap, mph.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_cap_mph: Option<f64>,
    /// Cruise-control set speed, mph, when the throttle was held to a constant speed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub set_speed_mph: Option<f64>,
    /// Who drove: a person, the built-in scripted expert, or a model.
    pub driver: SessionDriver,
    /// The model file that drove autonomous frames, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// Seed of the scripted expert or of the simulator.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Start of the recording, RFC 3339 UTC.
    pub started_at: String,
    /// Start of the recording, milliseconds since the Unix epoch; image names count from it.
    pub started_unix_ms: i64,
    /// The simulator's frame rate, when it has a fixed one (the built-in sim's; the Unity sim
    /// sends frames as fast as it renders, and `frames.csv` holds their times).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame_rate_hz: Option<f64>,
    /// Cameras recorded: any of `center`, `left`, `right`.
    pub cameras: Vec<String>,
    /// Set when the session was written by `pitwall export`: the source folder and revision.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exported_from: Option<String>,
    /// The world the built-in simulator rendered (its seed included), when not the plain one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub world: Option<crate::sim::world::World>,
}

impl SessionInfo {
    /// The same session, recording `world` when it is not the plain one.
    #[must_use]
    pub fn in_world(self, world: &crate::sim::world::World) -> Self {
        Self { world: (!world.is_plain()).then(|| world.clone()), ..self }
    }

    /// A session of pitwall's own simulator on `track`, all three cameras, started now.
    pub fn builtin(track: &str, frame_rate_hz: f64, driver: SessionDriver) -> Self {
        Self {
            track: Some(track.to_owned()),
            frame_rate_hz: Some(frame_rate_hz),
            cameras: ["center", "left", "right"].map(String::from).to_vec(),
            ..Self::started_now("builtin", driver)
        }
    }

    /// A session through the Unity simulator's link: the center camera, at the sim's own rate.
    pub fn udacity(driver: SessionDriver) -> Self {
        Self { cameras: vec!["center".into()], ..Self::started_now("udacity", driver) }
    }

    /// A session of the Donkey simulator: center camera only, no track known.
    pub fn donkey(driver: SessionDriver) -> Self {
        Self { cameras: vec!["center".into()], ..Self::started_now("donkey", driver) }
    }

    fn started_now(simulator: &str, driver: SessionDriver) -> Self {
        let now = crate::recording::clock::now_unix_ms();
        Self {
            pitwall_version: env!("CARGO_PKG_VERSION").into(),
            simulator: simulator.into(),
            track: None,
            speed_cap_mph: None,
            set_speed_mph: None,
            driver,
            model: None,
            seed: None,
            started_at: crate::recording::clock::Civil::from_unix_ms(now).rfc3339(),
            started_unix_ms: now,
            frame_rate_hz: None,
            cameras: Vec::new(),
            exported_from: None,
            world: None,
        }
    }

    /// The same, started at `unix_ms` instead.
    #[must_use]
    pub fn started_at(self, unix_ms: i64) -> Self {
        Self {
            started_at: crate::recording::clock::Civil::from_unix_ms(unix_ms).rfc3339(),
            started_unix_ms: unix_ms,
            ..self
        }
    }
}

/// Who drove a session, as `session.toml` names it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(from = "String", into = "String")]
pub enum SessionDriver {
    /// A person at the keyboard or the pad (`human`).
    Human,
    /// The built-in scripted expert (`expert-script`).
    ExpertScript,
    /// A model, with nobody at the wheel (`model`).
    Model,
    /// Any other name a file holds, kept as it is.
    Other(String),
}

impl std::fmt::Display for SessionDriver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Human => "human",
            Self::ExpertScript => "expert-script",
            Self::Model => "model",
            Self::Other(name) => name,
        })
    }
}

impl From<String> for SessionDriver {
    fn from(name: String) -> Self {
        match name.as_str() {
            // Drive-screen sessions named their driver `expert` before the type existed.
            "human" | "expert" => Self::Human,
            "expert-script" => Self::ExpertScript,
            "model" => Self::Model,
            _ => Self::Other(name),
        }
    }
}

impl From<SessionDriver> for String {
    fn from(driver: SessionDriver) -> Self {
        driver.to_string()
    }
}

impl std::str::FromStr for SessionDriver {
    type Err = std::convert::Infallible;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(Self::from(s.to_owned()))
    }
}

/// One row of `frames.csv`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FrameRecord {
    /// Frame index from 0, the row number in `driving_log.csv`.
    pub frame: u64,
    /// Seconds since the session started.
    pub t: f64,
    /// Laps completed when the frame was taken, when known.
    #[serde(default)]
    pub lap: Option<u32>,
    /// Who was driving.
    pub control: ControlMode,
    /// The expert's command (absent while the model drove and the expert did nothing).
    #[serde(default)]
    pub expert_steering: Option<f64>,
    /// The expert's command.
    #[serde(default)]
    pub expert_throttle: Option<f64>,
    /// The expert's command.
    #[serde(default)]
    pub expert_brake: Option<f64>,
    /// The model's prediction, when a model ran on this frame.
    #[serde(default)]
    pub model_steering: Option<f64>,
    /// The model's prediction.
    #[serde(default)]
    pub model_throttle: Option<f64>,
    /// The command sent to the simulator.
    pub steering: f64,
    /// The command sent to the simulator.
    pub throttle: f64,
    /// The command sent to the simulator.
    pub brake: f64,
    /// Speed, mph.
    pub speed_mph: f64,
    /// Built-in sim: offset from the centerline, metres, positive left.
    #[serde(default)]
    pub lateral_offset_m: Option<f64>,
    /// Built-in sim: a wheel was beyond an edge line.
    #[serde(default)]
    pub off_edge: Option<bool>,
    /// Built-in sim: a collision happened since the previous frame.
    #[serde(default)]
    pub collision: Option<bool>,
    /// The intervention this frame belongs to (1 for the session's first), while the expert
    /// had taken over from the model. Added after the first format: older files lack it.
    #[serde(default)]
    pub intervention: Option<u32>,
    /// The model file that ran on this frame, when one did (a session can load another model
    /// midway). Added after `intervention`: older files lack it.
    #[serde(default)]
    pub model_file: Option<String>,
    /// Built-in sim: distance along the lap, metres, for the track map. Added after
    /// `model_file`: older files lack it.
    #[serde(default)]
    pub s_m: Option<f64>,
}

impl FrameRecord {
    /// The executed command.
    pub fn executed(&self) -> Controls {
        Controls { steering: self.steering, throttle: self.throttle, brake: self.brake }
    }

    /// The expert's command, when one was recorded.
    pub fn expert(&self) -> Option<Controls> {
        Some(Controls {
            steering: self.expert_steering?,
            throttle: self.expert_throttle.unwrap_or(0.0),
            brake: self.expert_brake.unwrap_or(0.0),
        })
    }
}

/// One row of `driving_log.csv`: image paths as written (possibly empty) and the labels.
#[derive(Debug, Clone, PartialEq)]
pub struct LogRow {
    /// Center image path.
    pub center: String,
    /// Left image path (empty for center-only recordings).
    pub left: String,
    /// Right image path (empty for center-only recordings).
    pub right: String,
    /// Steering, -1..1.
    pub steering: f64,
    /// Throttle, 0..1.
    pub throttle: f64,
    /// Brake, 0..1.
    pub brake: f64,
    /// Speed, mph.
    pub speed: f64,
}

impl LogRow {
    /// The row as the Unity simulator writes it: bare commas, floats in plain decimal with
    /// single precision (Rust's shortest round-trip form, as close to .NET's `float.ToString()`
    /// as the formats allow, and never in exponent notation), and a trailing LF.
    pub fn to_line(&self) -> String {
        format!(
            "{},{},{},{},{},{},{}\n",
            self.center,
            self.left,
            self.right,
            self.steering as f32,
            self.throttle as f32,
            self.brake as f32,
            self.speed as f32
        )
    }
}

/// The `frames.csv` header line, from the serde field names.
pub fn frames_header() -> String {
    let mut w = csv::WriterBuilder::new().has_headers(true).from_writer(Vec::new());
    // Serializing plain fields into memory cannot fail.
    let _ = w.serialize(FrameRecord::default());
    let bytes = w.into_inner().unwrap_or_default();
    let text = String::from_utf8_lossy(&bytes);
    text.lines().next().unwrap_or_default().to_owned() + "\n"
}

/// One `frames.csv` row as a line with its LF.
pub fn frame_line(record: &FrameRecord) -> String {
    let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(Vec::new());
    // Plain numbers, enums and options: serialization into memory cannot fail.
    let _ = w.serialize(record);
    String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
}

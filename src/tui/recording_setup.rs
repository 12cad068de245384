//! What a recording's `session.toml` says about how it was driven, taken from the drive
//! screen's state when the recording starts rather than from the command line.

/// The facts of a recording as it starts.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingSetup {
    /// The model loaded (it drives autonomous frames), if any.
    pub model: Option<String>,
    /// The speed cap in force, mph.
    pub speed_cap_mph: f64,
    /// The cruise control's set speed, when a steering-only model holds it.
    pub set_speed_mph: Option<f64>,
    /// The cameras that will be written.
    pub cameras: Vec<String>,
}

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

impl RecordingSetup {
    /// A recording of `model` (its path, and whether it steers only) at these speeds, writing
    /// the side cameras when `side_cameras`.
    pub fn new(
        model: Option<(String, bool)>,
        speed_cap_mph: f64,
        set_speed_mph: f64,
        side_cameras: bool,
    ) -> Self {
        let steering_only = model.as_ref().is_some_and(|(_, s)| *s);
        let cameras: &[&str] =
            if side_cameras { &["center", "left", "right"] } else { &["center"] };
        Self {
            model: model.map(|(path, _)| path),
            speed_cap_mph,
            set_speed_mph: steering_only.then_some(set_speed_mph),
            cameras: cameras.iter().map(|c| (*c).to_owned()).collect(),
        }
    }
}

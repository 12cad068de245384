//! Which screen is on show. The drive screen is home: the others open over it and return to
//! it, and while one is open the keys and the tick go to it. Each screen owns its own state
//! here; what every screen shares (the link, the expert's control, the recording, the model,
//! the event log) stays on [`App`](super::App).

use super::history::HistoryView;
use super::picker::Picker;
use super::review::ReviewApp;

/// The screen on show.
#[derive(Debug, Clone, Default)]
pub enum Screen {
    /// Driving: the camera, the telemetry, the laps and the event log.
    #[default]
    Drive,
    /// The session picker, over the drive screen.
    Picker(Picker),
    /// The workspace history (the sim pauses).
    History(HistoryView),
    /// The train screen (the sim pauses; a run goes on after leaving it).
    Train,
    /// Review of a recorded session (the sim pauses).
    Review(Box<ReviewApp>),
}

impl Screen {
    /// Its name, for logs and tests.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Drive => "drive",
            Self::Picker(_) => "picker",
            Self::History(_) => "history",
            Self::Train => "train",
            Self::Review(_) => "review",
        }
    }

    /// Draws per second at most: review's 4x playback of a 10 Hz session shows 40 frames a
    /// second; the other screens follow a 10 Hz simulator.
    pub fn max_fps(&self) -> f64 {
        if matches!(self, Self::Review(_)) { 60.0 } else { 30.0 }
    }
}

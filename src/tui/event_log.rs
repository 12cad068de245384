//! The drive screen's event log and what the screen says about a recording as it starts: lines
//! stamped on one clock, scrolled back and forth, the last verdict pinned until dismissed; and
//! the `session.toml` facts taken from the app's state rather than the command line's.

use super::app::App;

/// What a recording's `session.toml` says about how it was driven, from the app's state at its
/// first frame rather than the command line's.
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

/// The evaluation verdict pinned above the event log until dismissed.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// Whether the model passed.
    pub pass: bool,
    /// The verdict line.
    pub text: String,
}

const LOG_LINES: usize = 500;
/// Lines one press of the log's scroll keys moves.
pub const LOG_SCROLL_STEP: usize = 5;

impl App {
    /// Adds a line to the event log, stamped with [`App::clock`]. A log scrolled back stays
    /// where it is.
    pub fn say(&mut self, message: impl Into<String>) {
        if self.log.len() == LOG_LINES {
            self.log.pop_front();
        }
        let at = self.clock();
        self.log.push_back((at, message.into()));
        if self.log_scroll > 0 {
            self.log_scroll = (self.log_scroll + 1).min(self.log.len() - 1);
        }
    }

    /// The event log's one clock: simulation time when the simulator is pitwall's own (it
    /// pauses with the sim, and lap times read on it), else wall time since pitwall started.
    pub fn clock(&self) -> f64 {
        match &self.link {
            Some(link) if link.truth => self.frame_t,
            _ => self.now,
        }
    }

    /// Whether [`App::clock`] is simulation time.
    pub fn clock_is_sim_time(&self) -> bool {
        self.link.as_ref().is_some_and(|l| l.truth)
    }

    /// What the next recording's `session.toml` should say (`all_cameras`: whether the left
    /// and right cameras are written too).
    pub fn recording_setup(&self, all_cameras: bool) -> RecordingSetup {
        let steering_only = self.model.as_ref().is_some_and(|m| m.heads == "steering");
        let side = all_cameras && self.link.as_ref().is_some_and(|l| l.side_cameras);
        let cameras: &[&str] = if side { &["center", "left", "right"] } else { &["center"] };
        RecordingSetup {
            model: self.model.as_ref().map(|m| m.path.clone()),
            speed_cap_mph: self.speed_cap_mph,
            set_speed_mph: steering_only.then_some(self.set_speed_mph),
            cameras: cameras.iter().map(|c| (*c).to_owned()).collect(),
        }
    }

    /// Scrolls the log back (`older`) or forward by [`LOG_SCROLL_STEP`] lines.
    pub(super) fn scroll_log(&mut self, older: bool) {
        self.log_scroll = if older {
            (self.log_scroll + LOG_SCROLL_STEP).min(self.log.len().saturating_sub(1))
        } else {
            self.log_scroll.saturating_sub(LOG_SCROLL_STEP)
        };
    }
}

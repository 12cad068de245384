//! The one event channel into the TUI loop, and the named threads that feed it: terminal input
//! ("terminal-input"), the tick ("tick"); the gamepad, simulator link and recorder threads send
//! into the same channel through their sinks.
//!
//! Every event is stamped with the time it happened, in seconds on the loop's clock, when it
//! is created, so `App::update` never reads a clock and the latency from a key press to the
//! simulator can be measured from the stamp.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;
use std::time::{Duration, Instant};

use std::path::PathBuf;

use crossterm::event::KeyEvent;

use super::review::journal_update::JournalUpdate;
use super::review::loader::LoadedFrame;
use super::training::TrainUpdate;
use crate::eval::EvalReport;
use crate::eval::history::Iteration;
use crate::input::gamepad::PadEvent;
use crate::link::LinkEvent;
use crate::recording::RecorderEvent;
use crate::recording::reader::Session;
use crate::workspace::SessionSummary;

/// Something the app reacts to, grouped by where it comes from.
#[derive(Debug, Clone)]
pub enum Event {
    /// From the terminal or a gamepad.
    Input(Input),
    /// Periodic: ramps advance, hand-backs time out, playback moves.
    Tick,
    /// The last redraw took this long, seconds (shown in the status bar).
    Redrawn(f64),
    /// From the simulator link.
    Link(LinkEvent),
    /// From the recorder.
    Recorder(RecorderEvent),
    /// From the workspace: what the loop read or started there.
    Workspace(WorkspaceEvent),
    /// From the training worker and the comparison evaluation.
    Training(TrainUpdate),
    /// From the review screen's workers and its journal.
    Review(ReviewEvent),
    /// Something to tell the user: it goes to the event log of the screen on show.
    Notice(Notice),
}

/// What the terminal and the gamepads report.
#[derive(Debug, Clone)]
pub enum Input {
    /// A key press, repeat or release.
    Key(KeyEvent),
    /// The terminal was resized.
    Resize(u16, u16),
    /// The terminal lost focus (held keys are let go: no release will come).
    FocusLost,
    /// Whether the terminal reports key releases (kitty keyboard protocol).
    KeyboardEnhancement(bool),
    /// A gamepad event.
    Pad(PadEvent),
}

/// What the loop found or started in the workspace.
#[derive(Debug, Clone)]
pub enum WorkspaceEvent {
    /// A recording started in this folder.
    RecordingStarted(PathBuf),
    /// A recording could not start.
    RecordingFailed(String),
    /// The sessions of the workspace, for the review picker.
    Sessions(Vec<SessionSummary>),
    /// The train screen's sessions and the loaded model's last evaluation.
    TrainSetup {
        /// The workspace's sessions.
        sessions: Vec<SessionSummary>,
        /// The last evaluation of the loaded model, from the history.
        previous_eval: Option<Box<EvalReport>>,
    },
    /// The workspace history's iterations table (for [`Command::LoadHistory`]).
    ///
    /// [`Command::LoadHistory`]: crate::tui::Command::LoadHistory
    History {
        /// One row per model.
        rows: Vec<Iteration>,
        /// Lines of the log that could not be read.
        warnings: Vec<String>,
    },
    /// The latest evaluations' edge excursions and collisions on a track, oldest first.
    PastIncidents {
        /// The track.
        track: String,
        /// The incidents.
        incidents: Vec<crate::sim::race::Incident>,
    },
    /// A session opened for review, at this frame.
    SessionOpened {
        /// Its index and journal.
        session: Arc<Session>,
        /// The frame to start on.
        frame: usize,
    },
    /// A session could not be opened for review.
    SessionFailed {
        /// Its folder.
        path: PathBuf,
        /// Why, on one line.
        reason: String,
    },
}

/// What the review screen's workers and its journal report.
#[derive(Debug, Clone)]
pub enum ReviewEvent {
    /// A frame's images were decoded.
    FrameImages(Box<LoadedFrame>),
    /// The journal changed (an edit, undo or redo was written).
    Journal(Box<JournalUpdate>),
    /// The model's steering for frames `start..`.
    Predictions {
        /// First frame.
        start: usize,
        /// One prediction per frame.
        steering: Vec<f64>,
    },
}

/// How much a notice matters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// For information.
    Info,
    /// Something did not happen as asked; nothing is lost.
    Warning,
    /// Something failed.
    Error,
}

/// A message for the user, typed by its level.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Notice {
    /// How much it matters.
    pub level: Level,
    /// What happened, one line.
    pub text: String,
}

impl Notice {
    /// For information.
    pub fn info(text: impl Into<String>) -> Self {
        Self { level: Level::Info, text: text.into() }
    }

    /// A warning.
    pub fn warning(text: impl Into<String>) -> Self {
        Self { level: Level::Warning, text: text.into() }
    }

    /// An error.
    pub fn error(text: impl Into<String>) -> Self {
        Self { level: Level::Error, text: text.into() }
    }
}

impl From<Notice> for Event {
    fn from(notice: Notice) -> Self {
        Self::Notice(notice)
    }
}

/// An event and when it happened.
#[derive(Debug, Clone)]
pub struct Stamped {
    /// Seconds on the loop's clock.
    pub t: f64,
    /// The event.
    pub event: Event,
}

/// Sends stamped events; cloneable into every worker's sink.
#[derive(Debug, Clone)]
pub struct EventSender {
    tx: Sender<Stamped>,
    origin: Instant,
}

impl EventSender {
    /// A sender on `tx` whose stamps count from `origin`.
    pub fn new(tx: Sender<Stamped>, origin: Instant) -> Self {
        Self { tx, origin }
    }

    /// Stamps and sends; returns false once the loop has gone.
    pub fn send(&self, event: Event) -> bool {
        let t = self.origin.elapsed().as_secs_f64();
        self.tx.send(Stamped { t, event }).is_ok()
    }

    /// The clock's origin.
    pub fn origin(&self) -> Instant {
        self.origin
    }
}

/// Ticks per second: the keyboard ramps advance and commands go out at this rate.
pub const TICK_HZ: u32 = 100;

/// Starts the "tick" thread.
pub fn spawn_tick(events: EventSender, stop: Arc<AtomicBool>) -> std::io::Result<()> {
    std::thread::Builder::new().name("tick".into()).spawn(move || {
        let period = Duration::from_secs_f64(1.0 / f64::from(TICK_HZ));
        let mut next = Instant::now();
        while !stop.load(Ordering::Relaxed) {
            next += period;
            std::thread::sleep(next.saturating_duration_since(Instant::now()));
            if !events.send(Event::Tick) {
                return;
            }
        }
    })?;
    Ok(())
}

/// Starts the "terminal-input" thread. It first asks whether the terminal supports keyboard
/// enhancement (up to 2 s on a terminal that never answers, so it runs here, after the first
/// frame is on screen, and it is the only reader of stdin), then reads events until `stop`.
pub fn spawn_terminal_input(
    events: EventSender,
    stop: Arc<AtomicBool>,
) -> std::io::Result<std::thread::JoinHandle<()>> {
    use crossterm::event::{self as ct, Event as CtEvent};
    std::thread::Builder::new().name("terminal-input".into()).spawn(move || {
        let enhanced = crossterm::terminal::supports_keyboard_enhancement().unwrap_or(false);
        events.send(Event::Input(Input::KeyboardEnhancement(enhanced)));
        while !stop.load(Ordering::Relaxed) {
            match ct::poll(Duration::from_millis(100)) {
                Ok(false) => continue,
                Ok(true) => {}
                Err(_) => return,
            }
            let event = match ct::read() {
                Ok(CtEvent::Key(k)) => Input::Key(k),
                Ok(CtEvent::Resize(w, h)) => Input::Resize(w, h),
                Ok(CtEvent::FocusLost) => Input::FocusLost,
                Ok(_) => continue,
                Err(_) => return,
            };
            if !events.send(Event::Input(event)) {
                return;
            }
        }
    })
}

/// Starts the "gamepad" thread, its events into the channel.
pub fn spawn_gamepad(events: EventSender, stop: Arc<AtomicBool>) -> std::io::Result<()> {
    crate::input::gamepad::spawn(
        move |e| {
            events.send(Event::Input(Input::Pad(e)));
        },
        stop,
    )?;
    Ok(())
}

/// Starts a "scripted-input" thread that plays a user's part (benchmarks, tests).
pub fn spawn_script(
    script: Box<dyn FnOnce(EventSender) + Send>,
    events: EventSender,
) -> std::io::Result<()> {
    std::thread::Builder::new().name("scripted-input".into()).spawn(move || script(events))?;
    Ok(())
}

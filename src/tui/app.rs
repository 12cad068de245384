//! The state every screen shares (the link, the expert's control, the recording, the model,
//! the event log), the [`Screen`] on show, and the one pure transition, [`App::update`]: an
//! event and its time in, commands out. No I/O, no clocks; the loop in [`super::session`]
//! executes the commands. Input and the tick go to the screen on show; what the link, the
//! recorder and the workers report goes to the shared state whichever screen shows.

use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::Arc;

use super::command::Command;
use super::control::{Control, Mode};
use super::event::{Event, Input, WorkspaceEvent};
use super::event_log::EventLog;
use super::laps::LapPanel;
use super::live_eval::LiveEval;
use super::practice::PracticeRun;
use super::screen::Screen;
pub use super::timing::Timing;
use super::training::TrainScreen;
use super::widgets::camera::CameraView;
use crate::input::Keymap;
use crate::input::keyboard::KeyReporting;
use crate::link::{LinkCommand, LinkFrame, LinkInfo};
use crate::model::pilot::Decision;
use crate::sim::practice::Failure;

/// The recording, as the indicator shows it.
#[derive(Debug, Clone, PartialEq)]
pub enum Recording {
    /// Not recording.
    Off,
    /// Asked the loop to start one.
    Starting,
    /// Recording into `dir`.
    On {
        /// The session folder.
        dir: PathBuf,
        /// Frames handed to the recorder.
        submitted: u64,
        /// Frames on disk.
        written: u64,
        /// Bytes written.
        bytes: u64,
        /// Simulation time of the first frame.
        start_t: Option<f64>,
    },
}

/// The loaded model.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelState {
    /// Its file name.
    pub name: String,
    /// Its path, as loaded (shared with every recorded frame it ran on).
    pub path: Arc<str>,
    /// Which heads are trained.
    pub heads: crate::model::TrainedHeads,
    /// Its latest decision.
    pub decision: Option<Decision>,
}

impl ModelState {
    /// Whether it steers only (its throttle head untrained): the cruise control holds its
    /// set speed.
    pub fn steers_only(&self) -> bool {
        self.heads.steers_only()
    }
}

/// Where leaving the review screen goes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum AfterReview {
    /// Back to the drive screen (review opened from it).
    #[default]
    Drive,
    /// Out of the program (`pitwall review`).
    Quit,
}

/// The shared state and the screen on show.
#[derive(Debug, Clone)]
#[expect(clippy::struct_excessive_bools, reason = "independent overlay flags, not a state machine")]
pub struct App {
    /// The screen on show.
    pub screen: Screen,
    /// Where leaving review goes.
    pub after_review: AfterReview,
    /// Bindings.
    pub keymap: Keymap,
    /// Who drives and the expert's input.
    pub control: Control,
    /// The link, once it said what it is.
    pub link: Option<LinkInfo>,
    /// Link status line ("connected", "waiting for the Unity sim").
    pub link_status: String,
    /// Whether frames are arriving.
    pub connected: bool,
    /// The latest camera image.
    pub camera: Option<CameraView>,
    /// The latest frame's telemetry (speed, executed command, by whom).
    pub last_frame: Option<LinkFrame>,
    /// Laps.
    pub laps: LapPanel,
    /// The model, when one is loaded.
    pub model: Option<ModelState>,
    /// Speed cap, mph.
    pub speed_cap_mph: f64,
    /// The model's set speed, mph.
    pub set_speed_mph: f64,
    /// Simulation paused.
    pub paused: bool,
    /// The recording.
    pub recording: Recording,
    /// Sim times of recently recorded frames (for "discard the last 10 s").
    pub(super) recorded_times: VecDeque<f64>,
    /// Gamepads connected, by id.
    pub pads: Vec<(usize, String)>,
    /// Why gamepads are unavailable, if they are.
    pub pad_error: Option<String>,
    /// Timing.
    pub timing: Timing,
    /// The event log, stamped on [`App::clock`].
    pub log: EventLog,
    /// Help overlay shown.
    pub show_help: bool,
    /// Lines the help overlay is scrolled down by.
    pub help_scroll: usize,
    /// Calibration view shown.
    pub show_calibration: bool,
    /// Track map shown.
    pub show_map: bool,
    /// The latest edge excursions and collisions, numbered, oldest first: the map's marks and
    /// what practice can go back to.
    pub incidents: VecDeque<Failure>,
    /// Incidents numbered so far.
    pub failures_seen: u32,
    /// The failure `next_failure` picked for `practice`.
    pub selected_failure: Option<u32>,
    /// The stretch being practised.
    pub practice: Option<PracticeRun>,
    /// The intervention in progress while recording: its number and its first frame.
    pub(super) intervention_from: Option<(u32, usize)>,
    /// A live evaluation in progress.
    pub evaluation: Option<LiveEval>,
    /// The recording and frame where the last evaluation failed, for `F`.
    pub failed_eval: Option<(PathBuf, usize)>,
    /// The train screen's choices and the training run (kept while other screens show).
    pub train: TrainScreen,
    /// Time of the latest event.
    pub now: f64,
    /// Simulation time of the latest frame.
    pub frame_t: f64,
    /// Set when the app should exit.
    pub quitting: bool,
}

/// Incidents the map keeps marks for.
pub const MAP_INCIDENTS: usize = 100;

/// The most recent seconds that "discard" removes.
pub const DISCARD_S: f64 = 10.0;

impl App {
    /// A fresh drive screen.
    pub fn new(keymap: Keymap, speed_cap_mph: f64, set_speed_mph: f64) -> Self {
        Self {
            screen: Screen::Drive,
            after_review: AfterReview::Drive,
            control: Control::new(&keymap),
            keymap,
            link: None,
            link_status: "starting".into(),
            connected: false,
            camera: None,
            last_frame: None,
            laps: LapPanel::default(),
            model: None,
            speed_cap_mph,
            set_speed_mph,
            paused: false,
            recording: Recording::Off,
            recorded_times: VecDeque::new(),
            pads: Vec::new(),
            pad_error: None,
            timing: Timing::default(),
            log: EventLog::default(),
            show_help: false,
            help_scroll: 0,
            show_calibration: false,
            show_map: false,
            incidents: VecDeque::new(),
            failures_seen: 0,
            selected_failure: None,
            practice: None,
            train: TrainScreen::default(),
            evaluation: None,
            failed_eval: None,
            intervention_from: None,
            now: 0.0,
            frame_t: 0.0,
            quitting: false,
        }
    }

    /// Adds a line to the event log, stamped with [`App::clock`].
    pub fn say(&mut self, message: impl Into<String>) {
        let at = self.clock();
        self.log.push(at, message.into());
    }

    /// The event log's one clock: simulation time when the simulator is pitwall's own (it
    /// pauses with the sim, and lap times read on it), else wall time since pitwall started.
    pub fn clock(&self) -> f64 {
        if self.clock_is_sim_time() { self.frame_t } else { self.now }
    }

    /// Whether [`App::clock`] is simulation time.
    pub fn clock_is_sim_time(&self) -> bool {
        self.link.as_ref().is_some_and(|l| l.truth)
    }

    /// Passes `Control`'s link commands on, saying in the log when a speed hold starts or ends,
    /// whichever way it came about (a takeover, a pedal, `k`, an evaluation's end).
    pub(super) fn send_control(
        &mut self,
        commands: impl IntoIterator<Item = LinkCommand>,
        out: &mut Vec<Command>,
    ) {
        for command in commands {
            match command {
                LinkCommand::HoldSpeed(Some(mph)) => {
                    self.say(format!("holding {mph:.0} mph until a pedal is touched"));
                }
                LinkCommand::HoldSpeed(None) if self.control.mode != Mode::Autonomous => {
                    self.say("speed hold off: the pedals drive");
                }
                _ => {}
            }
            out.push(Command::Link(command));
        }
    }

    /// Applies one event that happened at `t`; returns what the loop must do.
    pub fn update(&mut self, t: f64, event: Event) -> Vec<Command> {
        self.now = self.now.max(t);
        let before = self.control.mode;
        let mut out = Vec::new();
        match event {
            Event::Input(input) => self.input(t, input, &mut out),
            // Review has the keys and the clock to itself; driving waits, the sim is paused.
            Event::Tick if matches!(self.screen, Screen::Review(_)) => {
                self.review_update(t, Event::Tick, &mut out);
            }
            Event::Tick => self.refresh(t, false, &mut out),
            Event::Redrawn(s) => self.timing.redraw_s = Some(s),
            Event::Link(link) => self.link_event(t, link, &mut out),
            Event::Recorder(r) => self.recorder_event(r),
            Event::Workspace(w) => self.workspace_event(w, &mut out),
            Event::Training(update) => self.train_update(t, update, &mut out),
            Event::Review(r) => self.review_update(t, Event::Review(r), &mut out),
            Event::Notice(notice) => match &mut self.screen {
                Screen::Review(review) => review.say(notice.text),
                _ => self.say(notice.text),
            },
        }
        self.mark_intervention(before, &mut out);
        out
    }

    fn input(&mut self, t: f64, input: Input, out: &mut Vec<Command>) {
        match input {
            Input::Key(key) => self.key(t, &key, out),
            Input::KeyboardEnhancement(true) => {
                self.control.keyboard.set_reporting(KeyReporting::PressRelease);
                if let Screen::Review(review) = &mut self.screen {
                    review.control.keyboard.set_reporting(KeyReporting::PressRelease);
                }
                self.say("keyboard: press and release events (kitty protocol)");
                out.push(Command::EnableKeyboardEnhancement);
            }
            Input::KeyboardEnhancement(false) => {
                self.say("keyboard: no key releases from this terminal (repeat fallback)");
            }
            Input::Pad(pad) if matches!(self.screen, Screen::Review(_)) => {
                self.review_update(t, Event::Input(Input::Pad(pad)), out);
            }
            Input::Pad(pad) => self.pad(t, pad, out),
            Input::FocusLost => {
                self.control.keyboard.release_all(t);
                self.refresh(t, false, out);
            }
            Input::Resize(..) => {}
        }
    }

    fn workspace_event(&mut self, event: WorkspaceEvent, out: &mut Vec<Command>) {
        match event {
            // Stopped while it was starting (an evaluation aborted at once): close it again.
            WorkspaceEvent::RecordingStarted(_) if self.recording == Recording::Off => {
                out.push(Command::StopRecording);
            }
            WorkspaceEvent::RecordingStarted(dir) => {
                self.say(format!("recording into {}", dir.display()));
                self.recording =
                    Recording::On { dir, submitted: 0, written: 0, bytes: 0, start_t: None };
                self.recorded_times.clear();
            }
            WorkspaceEvent::RecordingFailed(message) => {
                if self.recording == Recording::Starting {
                    self.recording = Recording::Off;
                }
                self.say(message);
            }
            WorkspaceEvent::Sessions(sessions) => self.sessions_listed(sessions),
            WorkspaceEvent::TrainSetup { sessions, previous_eval } => {
                self.train_setup(sessions, previous_eval);
            }
            WorkspaceEvent::History { rows, warnings } => {
                if let Screen::History(view) = &mut self.screen {
                    view.rows = Some(rows);
                    view.warnings = warnings;
                }
            }
            WorkspaceEvent::PastIncidents { track, incidents } => {
                self.past_incidents(&track, &incidents);
            }
            WorkspaceEvent::SessionOpened { session, frame } => {
                self.open_review(session, frame, out);
            }
            WorkspaceEvent::SessionFailed { path, reason } => {
                self.say(format!("cannot review {}: {reason}", path.display()));
            }
        }
    }

    pub(super) fn refresh(&mut self, t: f64, key_pressed: bool, out: &mut Vec<Command>) {
        let executed = self.last_frame.as_ref().map(|f| f.executed).unwrap_or_default();
        let before = self.control.mode;
        let cruise = self.takeover_speed_mph();
        let commands = self.control.refresh(&self.keymap, t, key_pressed, executed, cruise);
        match (before, self.control.mode) {
            (Mode::Autonomous, Mode::Intervening) => self.say("expert took over"),
            (Mode::Intervening, Mode::Autonomous) => self.say("handed back to the model"),
            _ => {}
        }
        self.send_control(commands, out);
    }
}

//! The drive screen's state and its one pure transition, [`App::update`]: an event and its time
//! in, commands out. No I/O, no clocks; the loop in [`super::run`] executes the commands.

use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::Arc;

use crossterm::event::{KeyEvent, KeyEventKind};

use super::control::{Control, Mode};
use super::event::Event;
use super::event_log::EventLog;
use super::laps::LapPanel;
pub use super::timing::Timing;
use super::timing::push_sample;
use crate::input::Keymap;
use crate::input::keyboard::KeyReporting;
use crate::input::keys::KeyChord;
use crate::link::{LinkCommand, LinkFrame, LinkInfo};
use crate::model::pilot::Decision;
use crate::recording::RecordedFrame;
use crate::recording::edits::Edit;

/// What the loop does for the app.
#[derive(Debug, Clone)]
pub enum Command {
    /// Send to the simulator link.
    Link(LinkCommand),
    /// Start a new session in the workspace, with what is true as it starts.
    StartRecording(super::recording_setup::RecordingSetup),
    /// Hand a frame to the recorder.
    Record(Box<RecordedFrame>),
    /// Close the session cleanly.
    StopRecording,
    /// Append an edit to the session being recorded (discard, bookmark).
    Edit(Edit),
    /// List the workspace's sessions (answered with [`Event::Sessions`]).
    ListSessions,
    /// Pause driving and open this session in the review screen.
    Review(PathBuf),
    /// The same, at this frame.
    ReviewAt(PathBuf, usize),
    /// Open the train screen: list the sessions and find this model's last evaluation
    /// (answered with [`Event::TrainSetup`]).
    OpenTrain {
        /// The loaded model's path.
        model: Option<String>,
    },
    /// Start the training worker.
    StartTraining(Box<crate::tui::training::TrainRequest>),
    /// Cancel the training run after its current batch.
    CancelTraining,
    /// Read the workspace history (answered with [`Event::History`]).
    LoadHistory,
    /// Evaluate this model as the previous one was (answered with [`Event::Compared`]).
    Compare(PathBuf),
    /// Append an evaluation to the workspace history.
    RecordEval(Box<crate::eval::EvalReport>),
    /// Turn on key release reporting (kitty keyboard protocol).
    EnableKeyboardEnhancement,
    /// Leave.
    Quit,
}

/// The camera image on screen.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraView {
    /// Frame number.
    pub seq: u64,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// RGB8.
    pub rgb: Arc<[u8]>,
}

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
    /// "steering" or "steering+throttle".
    pub heads: String,
    /// Its latest decision.
    pub decision: Option<Decision>,
}

impl ModelState {
    /// Whether it steers only (its throttle head untrained): the cruise control holds its
    /// set speed.
    pub fn steers_only(&self) -> bool {
        self.heads == "steering"
    }
}

/// Everything the drive screen shows.
#[derive(Debug, Clone)]
#[expect(clippy::struct_excessive_bools, reason = "independent screen flags, not a state machine")]
pub struct App {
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
    /// The intervention in progress while recording: its number and its first frame.
    pub(super) intervention_from: Option<(u32, usize)>,
    /// A live evaluation in progress.
    pub evaluation: Option<super::live_eval::LiveEval>,
    /// The recording and frame where the last evaluation failed, for `F`.
    pub failed_eval: Option<(PathBuf, usize)>,
    /// The history screen, while shown.
    pub history: Option<super::history::HistoryView>,
    /// The train screen and the training run.
    pub train: crate::tui::training::TrainScreen,
    /// The session picker, when open: the sessions and the highlighted one.
    pub picker: Option<(Vec<crate::tui::workspace::SessionSummary>, usize)>,
    /// Time of the latest event.
    pub now: f64,
    /// Simulation time of the latest frame.
    pub frame_t: f64,
    /// Set when the app should exit.
    pub quitting: bool,
}

/// The most recent seconds that "discard" removes.
pub const DISCARD_S: f64 = 10.0;

impl App {
    /// A fresh drive screen.
    pub fn new(keymap: Keymap, speed_cap_mph: f64, set_speed_mph: f64) -> Self {
        Self {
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
            picker: None,
            train: crate::tui::training::TrainScreen::default(),
            evaluation: None,
            history: None,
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
            Event::Key(key) => self.key(t, &key, &mut out),
            Event::Tick => self.refresh(t, false, &mut out),
            Event::FocusLost => {
                self.control.keyboard.release_all(t);
                self.refresh(t, false, &mut out);
            }
            Event::KeyboardEnhancement(true) => {
                self.control.keyboard.set_reporting(KeyReporting::PressRelease);
                self.say("keyboard: press and release events (kitty protocol)");
                out.push(Command::EnableKeyboardEnhancement);
            }
            Event::KeyboardEnhancement(false) => {
                self.say("keyboard: no key releases from this terminal (repeat fallback)");
            }
            Event::Pad(pad) => self.pad(t, pad, &mut out),
            Event::Link(link) => self.link_event(t, link, &mut out),
            Event::Recorder(r) => self.recorder_event(r),
            // Stopped while it was starting (an evaluation aborted at once): close it again.
            Event::RecordingStarted(_) if self.recording == Recording::Off => {
                out.push(Command::StopRecording);
            }
            Event::RecordingStarted(dir) => {
                self.say(format!("recording into {}", dir.display()));
                self.recording =
                    Recording::On { dir, submitted: 0, written: 0, bytes: 0, start_t: None };
                self.recorded_times.clear();
            }
            Event::RecordingError(message) => {
                if self.recording == Recording::Starting {
                    self.recording = Recording::Off;
                }
                self.say(message);
            }
            // Review's events; the drive screen has none of them.
            Event::Sessions(sessions) if sessions.is_empty() => {
                self.say("no sessions in the workspace yet: record one with r");
            }
            Event::Sessions(sessions) => self.picker = Some((sessions, 0)),
            Event::TrainSetup { sessions, previous_eval } => {
                self.train_setup(sessions, previous_eval);
            }
            Event::Training(update) => self.train_update(t, update),
            Event::History { rows, warnings } => self.history_loaded(rows, warnings),
            Event::Compared(result) => self.compared(result, &mut out),
            Event::Resize(..)
            | Event::FrameImages(_)
            | Event::Journal(_)
            | Event::Predictions { .. } => {}
            Event::Redrawn(s) => {
                self.timing.redraw_s = Some(s);
                push_sample(&mut self.timing.redraw_samples, s);
            }
        }
        self.mark_intervention(before, &mut out);
        out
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

    fn key(&mut self, t: f64, key: &KeyEvent, out: &mut Vec<Command>) {
        if self.train.open {
            self.train_key(t, key, out);
            return;
        }
        if self.history.is_some() {
            self.history_key(t, key, out);
            return;
        }
        if self.picker.is_some() {
            if key.kind != KeyEventKind::Release {
                self.picker_key(key, out);
            }
            return;
        }
        let Some(action) =
            KeyChord::from_event(key).and_then(|c| self.keymap.keys.get(&c).copied())
        else {
            return;
        };
        match key.kind {
            KeyEventKind::Release => {
                self.control.keyboard.release(action, t);
                self.refresh(t, false, out);
            }
            // With release events a repeat changes nothing; without them repeats arrive as presses.
            KeyEventKind::Repeat
                if self.control.keyboard.reporting() == KeyReporting::PressRelease => {}
            KeyEventKind::Press | KeyEventKind::Repeat => {
                if action.is_held() {
                    if self.control.mode == Mode::Autonomous {
                        // Take over from where the model was, so the car neither lurches nor
                        // coasts; the press then acts on top of that.
                        let executed =
                            self.last_frame.as_ref().map(|f| f.executed).unwrap_or_default();
                        self.control.keyboard.seed(executed, t);
                    }
                    self.control.pending_input_t = Some(t);
                    self.control.keyboard.press(action, t);
                    self.refresh(t, true, out);
                } else if key.kind == KeyEventKind::Press {
                    self.action(t, action, out);
                }
            }
        }
    }

    /// The picker takes the arrows, enter and esc (and q) while it is open.
    fn picker_key(&mut self, key: &KeyEvent, out: &mut Vec<Command>) {
        use crossterm::event::KeyCode;
        let Some((sessions, selected)) = self.picker.as_mut() else { return };
        match key.code {
            KeyCode::Up => *selected = selected.saturating_sub(1),
            KeyCode::Down => *selected = (*selected + 1).min(sessions.len() - 1),
            KeyCode::Enter => {
                let path = sessions[*selected].path.clone();
                self.picker = None;
                out.push(Command::Review(path));
            }
            KeyCode::Esc | KeyCode::Char('q') => self.picker = None,
            _ => {}
        }
    }
}

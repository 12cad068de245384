//! The review screen's state and its pure transition, [`ReviewApp::update`]: scrubbing,
//! playback, selection, relabel prompts and overdub. Edits leave as commands; the loop writes
//! them to the journal and sends the new effective view back.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::sync::Arc;

use crossterm::event::{KeyCode, KeyEvent, KeyEventKind};

use super::diagnostics::Diagnostics;
use super::loader::{ImageSlot, LoadRequest, LoadedFrame};
use super::marks::EventKind;
use crate::input::Keymap;
use crate::input::keys::KeyChord;
use crate::recording::edits::{Edit, FrameRange, Labels};
use crate::recording::reader::Session;
use crate::recording::view::EffectiveView;
use crate::tui::control::Control;
use crate::tui::event::{Event, Input, ReviewEvent};

/// What the review loop does for the app.
#[derive(Debug, Clone, PartialEq)]
pub enum ReviewCommand {
    /// Decode these frames (the first is on screen; the rest are prefetch).
    Load(Vec<LoadRequest>),
    /// Validate and journal an edit.
    Edit(Edit),
    /// Undo the last edit in effect.
    Undo,
    /// Redo the last undone edit.
    Redo,
}

/// A prompt waiting for typed text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PromptKind {
    /// A frame number or a time in seconds (`95.5s`).
    GoTo,
    /// A value for the labels.
    Set,
    /// A factor.
    Scale,
    /// A delta.
    Offset,
    /// `N` (moving average) or `gS` (Gaussian sigma).
    Smooth,
    /// Frames, positive or negative.
    Shift,
    /// A tag name.
    Tag,
}

/// Playback state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Playback {
    /// Speed and direction: 1, 2, 4, or negative.
    pub rate: f64,
    /// Session time the playhead is at.
    pub clock: f64,
    /// Wall time of the last tick.
    pub last_t: f64,
}

/// An overdub in progress: the selection plays at 1x while the expert drives new labels.
#[derive(Debug, Clone, PartialEq)]
pub struct Overdub {
    /// The frames being re-driven.
    pub range: FrameRange,
    /// Steering recorded so far, one per frame from `range.start`.
    pub steering: Vec<f64>,
    /// Throttle recorded so far.
    pub throttle: Vec<f64>,
}

/// Frames decoded around the cursor, kept while within this many frames of it.
pub const CACHE_RADIUS: usize = 120;
/// Frames decoded ahead in the direction of travel.
pub const PREFETCH: usize = 40;

/// Everything the review screen shows.
#[derive(Debug, Clone)]
pub struct ReviewApp {
    /// Bindings (the `[review]` section; driving keys for overdub).
    pub keymap: Keymap,
    /// The session index.
    pub session: Arc<Session>,
    /// Its effective view (shared: each screen's snapshot of the state holds it too).
    pub view: Arc<EffectiveView>,
    /// What undo and redo would do.
    pub undo: Option<String>,
    /// What redo would redo.
    pub redo: Option<String>,
    /// The frame on screen.
    pub cursor: usize,
    /// Selection start.
    pub mark_in: Option<usize>,
    /// Selection end (inclusive).
    pub mark_out: Option<usize>,
    /// Playing, when it is.
    pub playback: Option<Playback>,
    /// Last playback rate (kept across pauses).
    pub rate: f64,
    /// What the event jumps go to.
    pub event_kind: EventKind,
    /// Which labels relabels change.
    pub labels: Labels,
    /// An open prompt and its text.
    pub prompt: Option<(PromptKind, String)>,
    /// Decoded frames.
    pub images: BTreeMap<usize, [ImageSlot; 3]>,
    requested: BTreeSet<usize>,
    /// The model's steering per frame, where it has been computed.
    pub predictions: Arc<Vec<Option<f64>>>,
    /// An overdub in progress.
    pub overdub: Option<Overdub>,
    /// Expert input for overdub.
    pub control: Control,
    /// Dataset diagnostics at the current revision.
    pub diagnostics: Diagnostics,
    /// Each frame's timeline mark at the current revision.
    pub frame_marks: Arc<[char]>,
    /// The panel over the screen, if one is open.
    pub overlay: Overlay,
    /// Lines the help is scrolled down by.
    pub help_scroll: usize,
    /// The session's track map, when its track is known and its frames are placed on it.
    pub track_map: Option<Arc<crate::sim::track::TrackMap>>,
    /// Recent messages, newest last.
    pub log: VecDeque<(f64, String)>,
    /// Time of the latest event.
    pub now: f64,
    /// Set when the app should exit.
    pub quitting: bool,
}

/// The panels that open over the review screen, one at a time.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Overlay {
    /// None: the screen itself.
    #[default]
    None,
    /// The keys.
    Help,
    /// The dataset diagnostics.
    Diagnostics,
    /// The track map.
    Map,
}

impl Overlay {
    /// `panel` when another (or none) shows, none when `panel` already does.
    pub fn toggled(self, panel: Self) -> Self {
        if self == panel { Self::None } else { panel }
    }
}

impl ReviewApp {
    /// The review of `session`, cursor on the first frame.
    pub fn new(
        keymap: Keymap,
        session: Arc<Session>,
        undo: Option<String>,
        redo: Option<String>,
    ) -> Self {
        let view = session.effective();
        let diagnostics = Diagnostics::of(&session, &view);
        let track_map = track_map_of(&session);
        let n = session.frames.len();
        let mut app = Self {
            control: Control::new(&keymap),
            keymap,
            session,
            view: Arc::new(view),
            undo,
            redo,
            cursor: 0,
            mark_in: None,
            mark_out: None,
            playback: None,
            rate: 1.0,
            event_kind: EventKind::Any,
            labels: Labels::Steering,
            prompt: None,
            images: BTreeMap::new(),
            requested: BTreeSet::new(),
            predictions: Arc::new(vec![None; n]),
            overdub: None,
            diagnostics,
            frame_marks: Arc::from([]),
            overlay: Overlay::None,
            help_scroll: 0,
            track_map,
            log: VecDeque::new(),
            now: 0.0,
            quitting: false,
        };
        app.frame_marks = super::marks::marks_of(&app.session, &app.view).into();
        for w in app.session.warnings.clone().into_iter().take(3) {
            app.say(w);
        }
        app
    }

    /// Frames in the session.
    pub fn len(&self) -> usize {
        self.session.frames.len()
    }

    /// Whether the session has no frames.
    pub fn is_empty(&self) -> bool {
        self.session.frames.is_empty()
    }

    /// The selection, when both ends are set (in either order).
    pub fn selection(&self) -> Option<FrameRange> {
        let (a, b) = (self.mark_in?, self.mark_out?);
        Some(FrameRange::new(a.min(b), a.max(b) + 1))
    }

    /// Adds a line to the log.
    pub fn say(&mut self, message: impl Into<String>) {
        if self.log.len() == 50 {
            self.log.pop_front();
        }
        self.log.push_back((self.now, message.into()));
    }

    /// Applies one event that happened at `t`.
    pub fn update(&mut self, t: f64, event: Event) -> Vec<ReviewCommand> {
        self.now = self.now.max(t);
        let mut out = Vec::new();
        match event {
            Event::Input(Input::Key(key)) => self.key(t, &key, &mut out),
            Event::Tick => self.tick(t, &mut out),
            Event::Review(ReviewEvent::FrameImages(frame)) => self.loaded(*frame),
            Event::Review(ReviewEvent::Journal(update)) => {
                let update = *update;
                self.diagnostics = super::diagnostics::Diagnostics::of(&self.session, &update.view);
                self.view = Arc::new(update.view);
                self.frame_marks = super::marks::marks_of(&self.session, &self.view).into();
                self.undo = update.undo;
                self.redo = update.redo;
                self.say(update.message);
            }
            Event::Review(ReviewEvent::Predictions { start, steering }) => {
                // Copied only if a screen's snapshot still holds the old ones.
                let predictions = Arc::make_mut(&mut self.predictions);
                for (k, v) in steering.into_iter().enumerate() {
                    if let Some(slot) = predictions.get_mut(start + k) {
                        *slot = Some(v);
                    }
                }
            }
            Event::Input(Input::Pad(crate::input::gamepad::PadEvent::Axis {
                axis, value, ..
            })) => {
                self.control.pad_raw.insert(axis, value);
            }
            Event::Notice(notice) => self.say(notice.text),
            _ => {}
        }
        out
    }

    fn key(&mut self, t: f64, key: &KeyEvent, out: &mut Vec<ReviewCommand>) {
        if self.prompt.is_some() {
            if key.kind != KeyEventKind::Release {
                self.prompt_key(key, out);
            }
            return;
        }
        let Some(chord) = KeyChord::from_event(key) else { return };
        // While overdubbing, the drive screen's driving keys drive.
        if self.overdub.is_some()
            && let Some(&a) = self.keymap.keys.get(&chord).filter(|a| a.is_held())
        {
            match key.kind {
                KeyEventKind::Release => self.control.keyboard.release(a, t),
                _ => self.control.keyboard.press(a, t),
            }
            return;
        }
        if key.kind == KeyEventKind::Release {
            return;
        }
        if let Some(&action) = self.keymap.review_keys.get(&chord) {
            self.action(t, action, out);
        }
    }

    fn prompt_key(&mut self, key: &KeyEvent, out: &mut Vec<ReviewCommand>) {
        let Some((kind, text)) = self.prompt.as_mut() else { return };
        match key.code {
            KeyCode::Esc => self.prompt = None,
            KeyCode::Backspace => {
                text.pop();
            }
            KeyCode::Enter => {
                let (kind, text) = (*kind, text.clone());
                self.prompt = None;
                self.submit(kind, &text, out);
            }
            KeyCode::Char(c) if text.len() < 40 => text.push(c),
            _ => {}
        }
    }

    /// Moves the cursor and asks for the frames around it.
    pub fn seek(&mut self, frame: usize, out: &mut Vec<ReviewCommand>) {
        if self.is_empty() {
            return;
        }
        let forward = frame >= self.cursor;
        self.cursor = frame.min(self.len() - 1);
        self.images.retain(|&i, _| i.abs_diff(frame) <= CACHE_RADIUS);
        self.requested.retain(|&i| i.abs_diff(frame) <= CACHE_RADIUS);
        let ahead: Vec<usize> = if forward {
            (self.cursor..(self.cursor + PREFETCH).min(self.len())).collect()
        } else {
            (self.cursor.saturating_sub(PREFETCH)..=self.cursor).rev().collect()
        };
        let wanted: Vec<LoadRequest> = ahead
            .into_iter()
            .filter(|i| !self.images.contains_key(i))
            .filter(|i| *i == self.cursor || !self.requested.contains(i))
            .map(|i| self.load_request(i))
            .collect();
        if !wanted.is_empty() {
            for r in &wanted {
                self.requested.insert(r.index);
            }
            out.push(ReviewCommand::Load(wanted));
        }
    }

    fn load_request(&self, index: usize) -> LoadRequest {
        let f = &self.session.frames[index];
        LoadRequest { index, files: f.images.clone().map(|i| i.map(|i| (i.path, i.present))) }
    }

    fn loaded(&mut self, mut frame: LoadedFrame) {
        if frame.index.abs_diff(self.cursor) > CACHE_RADIUS {
            return;
        }
        for slot in &mut frame.images {
            if let ImageSlot::Loaded(view) = slot {
                view.seq = frame.index as u64;
            }
        }
        self.images.insert(frame.index, frame.images);
    }

    /// Session time of frame `i`.
    pub fn time_of(&self, i: usize) -> f64 {
        self.session.frames.get(i).map_or(0.0, |f| f.t)
    }

    /// The frame at or just before session time `t`.
    pub fn frame_at(&self, t: f64) -> usize {
        self.session.frames.partition_point(|f| f.t <= t).saturating_sub(1)
    }

    fn tick(&mut self, t: f64, out: &mut Vec<ReviewCommand>) {
        let Some(mut play) = self.playback else { return };
        play.clock += (t - play.last_t) * play.rate;
        play.last_t = t;
        let end = self.overdub.as_ref().map_or(self.len(), |o| o.range.end);
        let target = self.frame_at(play.clock).min(end.saturating_sub(1));
        if self.overdub.is_some() {
            self.overdub_frames(t, target);
        }
        let at_end = (play.rate > 0.0 && play.clock >= self.time_of(end.saturating_sub(1)) + 0.1)
            || (play.rate < 0.0 && target == 0 && play.clock < self.time_of(0));
        self.playback = Some(play);
        if target != self.cursor {
            self.seek(target, out);
        }
        if at_end {
            self.playback = None;
            if self.overdub.is_some() {
                self.finish_overdub(out);
            } else {
                self.say("end of session");
            }
        }
    }

    pub(super) fn play(&mut self, rate: f64, t: f64) {
        self.rate = rate;
        self.playback = Some(Playback { rate, clock: self.time_of(self.cursor), last_t: t });
    }
}

/// The map of the session's track, when it is a built-in track and the frames say where
/// they were on it.
pub fn track_map_of(session: &Session) -> Option<Arc<crate::sim::track::TrackMap>> {
    let name = session.info.as_ref()?.track.as_deref()?;
    let placed = session.frames.iter().any(|f| f.record.as_ref().is_some_and(|r| r.s_m.is_some()));
    let track = crate::sim::track::Track::builtin_names()
        .contains(&name)
        .then(|| crate::sim::track::Track::builtin(name).ok())??;
    placed.then(|| Arc::new(crate::sim::track::TrackMap::of(&track)))
}

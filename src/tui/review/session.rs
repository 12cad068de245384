//! `pitwall review SESSION`: opens the session, starts the workers, runs the loop, and executes
//! the app's commands: decodes through the frame loader, edits, undo and redo through the
//! journal (validated first, one synced line each).

use std::io::IsTerminal as _;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{RecvTimeoutError, channel};
use std::time::{Duration, Instant};

use anyhow::{Context as _, bail};
use ratatui::Terminal;
use ratatui::backend::Backend;

use super::app::{JournalUpdate, ReviewApp, ReviewCommand};
use super::loader::FrameLoader;
use super::render::{ReviewPanes, render};
use crate::input::keymap::Keymap;
use crate::recording::edits::Edit;
use crate::recording::journal::Journal;
use crate::recording::reader::Session;
use crate::recording::view::EffectiveView;
use crate::tui::Inputs;
use crate::tui::event::{self, Event, EventSender};

/// What `pitwall review` was asked for.
#[derive(Debug, Clone)]
pub struct ReviewOptions {
    /// The session folder.
    pub session: PathBuf,
    /// A model whose predictions to plot.
    pub model: Option<PathBuf>,
    /// `--keymap`.
    pub keymap: Option<String>,
}

/// One line for an edit: "delete 100..120", "set steering 0.1 on 5..9".
pub fn describe(edit: &Edit) -> String {
    let r = edit.range();
    let span = format!("{}..{}", r.start, r.end);
    match edit {
        Edit::Delete { .. } => format!("delete {span}"),
        Edit::Restore { .. } => format!("restore {span}"),
        Edit::Set { value, .. } => format!("set {value} on {span}"),
        Edit::Scale { factor, .. } => format!("scale x{factor} on {span}"),
        Edit::Offset { delta, .. } => format!("offset {delta:+} on {span}"),
        Edit::Smooth { .. } => format!("smooth {span}"),
        Edit::Interpolate { .. } => format!("interpolate {span}"),
        Edit::Shift { frames, .. } => format!("shift {frames:+} on {span}"),
        Edit::Tag { tag, .. } => format!("tag {tag} on {span}"),
        Edit::Untag { tag, .. } => format!("untag {tag} on {span}"),
        Edit::Overdub { .. } => format!("overdub {span}"),
    }
}

/// Runs the review screen until the user quits.
pub fn run(options: &ReviewOptions) -> anyhow::Result<()> {
    // Bad input is reported first, with or without a terminal.
    let keymap = Keymap::for_user(options.keymap.clone())?;
    let session = Session::open(&options.session)?;
    if session.frames.is_empty() {
        bail!("{}: the session has no frames", options.session.display());
    }
    if !std::io::stdout().is_terminal() || !std::io::stdin().is_terminal() {
        bail!(
            "the review screen needs a terminal; `pitwall info` and `pitwall export` work headless"
        );
    }
    let mut terminal = crate::tui::terminal::enter().context("cannot set up the terminal")?;
    let result =
        review(&mut terminal, session, keymap, options.model.clone(), Inputs::Devices, 0, None)
            .map(drop);
    crate::tui::terminal::restore();
    result
}

/// The loop's own state.
struct Executor {
    session: Arc<Session>,
    journal: Journal,
    loader: FrameLoader,
    events: EventSender,
}

impl Executor {
    fn execute(&mut self, command: ReviewCommand) {
        match command {
            ReviewCommand::Load(requests) => self.loader.request(requests),
            ReviewCommand::Edit(edit) => {
                let result = edit
                    .validate(self.session.frames.len())
                    .and_then(|()| self.journal.push(edit.clone()));
                match result {
                    Ok(rev) => self.publish(format!("rev {rev}: {}", describe(&edit))),
                    Err(e) => {
                        self.events.send(Event::RecordingError(format!("edit not saved: {e}")));
                    }
                }
            }
            ReviewCommand::Undo
                if matches!(
                    self.journal.undoable(),
                    Some(Edit::Tag { tag, .. }) if crate::dagger::is_intervention_tag(tag)
                ) =>
            {
                self.events.send(Event::RecordingError(
                    "nothing more to undo: the edits before are the recorder's intervention \
                     tags, which training uses (delete or retag frames to change them)"
                        .into(),
                ));
            }
            ReviewCommand::Undo | ReviewCommand::Redo => {
                let undo = command == ReviewCommand::Undo;
                let what = if undo { self.journal.undoable() } else { self.journal.redoable() }
                    .map(describe);
                let result = if undo { self.journal.undo() } else { self.journal.redo() };
                match (result, what) {
                    (Ok(Some(_)), Some(what)) => {
                        self.publish(format!("{} {what}", if undo { "undid" } else { "redid" }));
                    }
                    (Ok(_), _) => {
                        self.events.send(Event::RecordingError(format!(
                            "nothing to {}",
                            if undo { "undo" } else { "redo" }
                        )));
                    }
                    (Err(e), _) => {
                        self.events
                            .send(Event::RecordingError(format!("journal not written: {e}")));
                    }
                }
            }
            ReviewCommand::EnableKeyboardEnhancement => {
                if let Err(e) = crate::tui::terminal::enable_key_releases() {
                    self.events
                        .send(Event::RecordingError(format!("cannot enable key releases: {e}")));
                }
            }
            ReviewCommand::Quit => {}
        }
    }

    fn publish(&self, message: String) {
        let update = JournalUpdate {
            view: EffectiveView::with_journal(&self.session, &self.journal),
            undo: self.journal.undoable().map(describe),
            redo: self.journal.redoable().map(describe),
            message,
        };
        self.events.send(Event::Journal(Box::new(update)));
    }
}

/// What the loop did, for benchmarks: when keys arrived, and what each draw showed.
#[derive(Debug, Clone, Default)]
pub struct Trace {
    /// Stamps of key events, seconds.
    pub keys: Vec<f64>,
    /// One entry per draw.
    pub draws: Vec<Drawn>,
}

/// One draw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drawn {
    /// When the draw finished, seconds on the events' clock.
    pub t: f64,
    /// The frame on screen.
    pub cursor: usize,
    /// Whether its center image was decoded (not "loading…").
    pub image: bool,
}

/// Draws per second at most: 4x playback of a 10 Hz session shows 40 frames a second.
const MAX_FPS: f64 = 60.0;

/// Runs the review loop on `terminal`, from frame `start`, until the user (or the script of
/// `inputs`) quits; returns the final state. `trace`, when given, records keys and draws.
pub fn review<B: Backend>(
    terminal: &mut Terminal<B>,
    session: Session,
    keymap: Keymap,
    model: Option<PathBuf>,
    inputs: Inputs,
    start: usize,
    trace: Option<&mut Trace>,
) -> anyhow::Result<ReviewApp>
where
    B::Error: Send + Sync + 'static,
{
    let (tx, rx) = channel();
    let events = EventSender::new(tx, Instant::now());
    let stop = Arc::new(AtomicBool::new(false));
    let journal = session.journal.clone();
    let session = Arc::new(session);
    let mut app = ReviewApp::new(
        keymap,
        session.clone(),
        journal.undoable().map(describe),
        journal.redoable().map(describe),
    );
    let mut exec = Executor {
        session: session.clone(),
        journal,
        loader: FrameLoader::spawn(events.clone())?,
        events: events.clone(),
    };
    let mut panes = ReviewPanes::default();
    let mut first = Vec::new();
    app.seek(start, &mut first);
    for c in first {
        exec.execute(c);
    }
    terminal.draw(|f| render(&app, &mut panes, f.area(), f.buffer_mut()))?;
    event::spawn_tick(events.clone(), stop.clone())?;
    match inputs {
        Inputs::Devices => {
            event::spawn_terminal_input(events.clone(), stop.clone())?;
            event::spawn_gamepad(events.clone(), stop.clone())?;
        }
        Inputs::Scripted(script) => event::spawn_script(script, events.clone())?,
    }
    if let Some(model) = model {
        super::predictor::spawn(model, session.clone(), events.clone(), stop.clone())?;
    }
    let mut no_trace = Trace::default();
    let trace = trace.unwrap_or(&mut no_trace);
    let result = run_loop(terminal, &mut app, &mut exec, &mut panes, &rx, trace);
    stop.store(true, Ordering::Relaxed);
    // Edits made just before quitting are on disk; let the state returned say so too.
    for stamped in rx.try_iter() {
        if matches!(stamped.event, Event::Journal(_) | Event::RecordingError(_)) {
            app.update(stamped.t, stamped.event);
        }
    }
    result.map(|()| app)
}

fn run_loop<B: Backend>(
    terminal: &mut Terminal<B>,
    app: &mut ReviewApp,
    exec: &mut Executor,
    panes: &mut ReviewPanes,
    rx: &std::sync::mpsc::Receiver<crate::tui::event::Stamped>,
    trace: &mut Trace,
) -> anyhow::Result<()>
where
    B::Error: Send + Sync + 'static,
{
    let frame_gap = Duration::from_secs_f64(1.0 / MAX_FPS);
    let mut last_draw = Instant::now();
    let mut dirty = false;
    while !app.quitting {
        let wait = if dirty {
            frame_gap.saturating_sub(last_draw.elapsed())
        } else {
            Duration::from_millis(100)
        };
        let mut pending = Vec::new();
        match rx.recv_timeout(wait) {
            Ok(e) => pending.push(e),
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => return Ok(()),
        }
        pending.extend(rx.try_iter());
        for stamped in pending {
            if matches!(stamped.event, Event::Key(_)) {
                trace.keys.push(stamped.t);
            }
            let tick = matches!(stamped.event, Event::Tick);
            let cursor = app.cursor;
            let commands = app.update(stamped.t, stamped.event);
            dirty |= !tick || cursor != app.cursor || !commands.is_empty();
            for c in commands {
                exec.execute(c);
            }
        }
        if dirty && last_draw.elapsed() >= frame_gap {
            terminal.draw(|f| render(app, panes, f.area(), f.buffer_mut()))?;
            last_draw = Instant::now();
            dirty = false;
            let image = matches!(
                app.images.get(&app.cursor),
                Some([super::loader::ImageSlot::Loaded(_), ..])
            );
            let t = exec.events.origin().elapsed().as_secs_f64();
            trace.draws.push(Drawn { t, cursor: app.cursor, image });
        }
    }
    Ok(())
}

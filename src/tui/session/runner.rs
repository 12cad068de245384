//! The loop itself: its state (the link, the recorder, the workspace reader, the open review's
//! desk, the training worker, the painter), the wait-drain-update-execute-hand-over cycle, the
//! execution of every [`Command`], and the one function that draws whichever screen is on
//! show (on the painter's thread). Its start and end are in `lifecycle`.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use ratatui::buffer::Buffer;

use super::painter::Painter;
use super::trace::{Drawn, KeyWait, TickSeen, Trace};
use super::workspace_reader::{ReadRequest, WorkspaceReader};
use crate::link::{LinkCommand, SimLink};
use crate::recording::{Recorder, SessionInfo};
use crate::tui::app::App;
use crate::tui::command::Command;
use crate::tui::event::{Event, EventSender, Notice, Stamped};
use crate::tui::review::desk::ReviewDesk;
use crate::tui::review::loader::ImageSlot;
use crate::tui::review::render::ReviewPanes;
use crate::tui::screen::Screen;
use crate::tui::widgets::camera::CameraPane;

/// What the loop is given to run with.
pub(crate) struct Parts {
    /// The simulator, if there is one (`pitwall review` has none).
    pub link: Option<Box<dyn SimLink>>,
    /// What a recording started now says about itself (none: this loop does not record).
    pub session_info: Option<SessionInfo>,
    /// Where sessions, models and the history live.
    pub workspace: PathBuf,
    /// The model loaded at start.
    pub model: Option<PathBuf>,
    /// The track's name or file (the train screen's evaluations run on it).
    pub track: String,
    /// When recordings are made durable.
    pub sync: crate::recording::SyncPolicy,
}

pub(crate) struct Loop {
    pub(super) link: Option<Box<dyn SimLink>>,
    pub(super) recorder: Option<Recorder>,
    /// The journal of the session being recorded.
    pub(super) journal: Option<crate::recording::journal::Journal>,
    pub(super) submitted: usize,
    pub(super) session_info: Option<SessionInfo>,
    pub(super) workspace: PathBuf,
    pub(super) sync: crate::recording::SyncPolicy,
    pub(super) events: EventSender,
    pub(super) reader: WorkspaceReader,
    /// The open review's journal and workers.
    pub(super) desk: Option<ReviewDesk>,
    /// The terminal's thread, which draws and writes each snapshot handed over.
    pub(super) painter: Painter<App>,
    pub(super) last_draw: Option<Instant>,
    /// The terminal-input thread and its stop flag.
    pub(super) input: Option<(std::thread::JoinHandle<()>, Arc<AtomicBool>)>,
    /// The model loaded last (review's predictions follow it).
    pub(super) model: Option<PathBuf>,
    pub(super) track: String,
    /// The training run's thread, while one runs (or until the next starts).
    pub(super) trainer: Option<crate::tui::training::TrainWorker>,
    pub(super) trace: Option<Trace>,
    /// The last hand-over's start and end, seconds on the events' clock (for the trace).
    pub(super) last_draw_span: (f64, f64),
    /// Each review screen handed over, by its number, until the painter says which reached
    /// the terminal and when (for the trace).
    pub(super) review_handed: Vec<(u64, Drawn)>,
    /// When the loop last woke, and how many events it has handled since (for the trace).
    pub(super) batch: (f64, u32),
}

impl Loop {
    pub(super) fn cycle(&mut self, app: &mut App, rx: &Receiver<Stamped>) -> anyhow::Result<()> {
        let mut dirty = true;
        loop {
            let frame_gap = Duration::from_secs_f64(1.0 / app.screen.max_fps());
            let wait = match self.last_draw {
                Some(at) if dirty => frame_gap.saturating_sub(at.elapsed()),
                _ => Duration::from_millis(100),
            };
            let received = rx.recv_timeout(wait);
            self.batch = (self.events.origin().elapsed().as_secs_f64(), 0);
            match received {
                Ok(stamped) => dirty |= self.handle(app, stamped),
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => return Ok(()),
            }
            while let Ok(stamped) = rx.try_recv() {
                dirty |= self.handle(app, stamped);
            }
            if app.quitting {
                return Ok(());
            }
            if dirty && self.last_draw.is_none_or(|at| at.elapsed() >= frame_gap) {
                if let Some(seconds) = self.draw(app)? {
                    let now = self.events.origin().elapsed().as_secs_f64();
                    app.update(now, Event::Redrawn(seconds));
                }
                dirty = false;
            }
        }
    }

    /// Applies one event and executes its commands; returns whether the screen may have changed.
    fn handle(&mut self, app: &mut App, stamped: Stamped) -> bool {
        let tick = matches!(stamped.event, Event::Tick);
        let is_key = matches!(stamped.event, Event::Input(crate::tui::event::Input::Key(_)));
        let dequeued = self.events.origin().elapsed().as_secs_f64();
        if let Some(trace) = &mut self.trace {
            let now = dequeued;
            match &stamped.event {
                Event::Tick if trace.every_event => trace.ticks.push(TickSeen {
                    t: stamped.t,
                    lag_s: now - stamped.t,
                    screen: app.screen.name(),
                }),
                Event::Input(crate::tui::event::Input::Key(_)) if trace.every_event => {
                    trace.keys.push(stamped.t);
                }
                _ => {}
            }
        }
        let cursor = review_cursor(app);
        let stamped_t = stamped.t;
        let commands = app.update(stamped.t, stamped.event);
        let updated = self.events.origin().elapsed().as_secs_f64();
        let carries_input = commands
            .iter()
            .any(|c| matches!(c, Command::Link(LinkCommand::Expert { input_t: Some(_), .. })));
        let changed = !tick || !commands.is_empty() || review_cursor(app) != cursor;
        let mut sent = f64::NAN;
        for command in commands {
            if matches!(&command, Command::Link(LinkCommand::Expert { input_t: Some(_), .. })) {
                sent = self.events.origin().elapsed().as_secs_f64();
            }
            self.execute(app, command);
        }
        if let (true, true, Some(trace)) = (is_key, carries_input, &mut self.trace) {
            let (start, end) = self.last_draw_span;
            trace.key_waits.push(KeyWait {
                t: stamped_t,
                woke: self.batch.0,
                dequeued,
                updated,
                sent,
                behind_handover_s: (start <= stamped_t && stamped_t < end).then_some(end - start),
                queued_before: self.batch.1,
            });
        }
        self.batch.1 += 1;
        changed
    }

    /// Hands a snapshot of `app` to the painter, which draws the screen on show from it;
    /// returns how long the painter's last screen took to draw and write, seconds, if it
    /// finished one since the last hand-over.
    pub(super) fn draw(&mut self, app: &App) -> anyhow::Result<Option<f64>> {
        let started = Instant::now();
        let (number, painted) = self.painter.submit(Box::new(app.clone()))?;
        self.last_draw = Some(Instant::now());
        let seconds = started.elapsed().as_secs_f64();
        let finished = self.events.origin().elapsed().as_secs_f64();
        self.last_draw_span = (finished - seconds, finished);
        if let Some(trace) = &mut self.trace {
            trace.handovers.push((finished, seconds));
            if let (true, Screen::Review(review)) = (trace.every_event, &app.screen) {
                let image =
                    matches!(review.images.get(&review.cursor), Some([ImageSlot::Loaded(_), ..]));
                // Timed when the painter says it reached the terminal.
                let drawn = Drawn { t: f64::NAN, cursor: review.cursor, image };
                self.review_handed.push((number, drawn));
            }
        }
        Ok(painted)
    }

    pub(super) fn execute(&mut self, app: &App, command: Command) {
        match command {
            Command::Link(c) => {
                if let LinkCommand::LoadModel(path) = &c {
                    self.model = Some(path.clone());
                }
                if let Some(link) = &mut self.link {
                    link.send(c);
                }
            }
            Command::OpenTrain { model } => self.reader.request(ReadRequest::TrainSetup { model }),
            Command::LoadHistory => self.reader.request(ReadRequest::History),
            Command::LoadPastIncidents(track) => {
                self.reader.request(ReadRequest::PastIncidents { track });
            }
            Command::ListSessions => self.reader.request(ReadRequest::Sessions),
            Command::OpenSession { path, frame } => {
                self.reader.request(ReadRequest::OpenSession { path, frame });
            }
            Command::StartReview(session) => self.start_review(session),
            Command::Review(c) => {
                if let Some(desk) = &mut self.desk {
                    desk.execute(c);
                }
            }
            Command::CloseReview => {
                if let Some(desk) = self.desk.take() {
                    desk.close();
                }
            }
            Command::StartTraining(request) => self.start_training(*request),
            Command::Compare(model) => self.compare(app, model),
            Command::CancelTraining => {
                if let Some(worker) = &self.trainer {
                    worker.cancel();
                }
            }
            Command::StartRecording(setup) => self.start_recording(setup),
            Command::Record(frame) => {
                if let Some(r) = &self.recorder {
                    match r.try_submit(*frame) {
                        Ok(true) => self.submitted += 1,
                        Ok(false) => {
                            if let Some(trace) = &mut self.trace {
                                trace.frames_not_recorded += 1;
                            }
                            self.tell(Notice::warning(
                                "the recorder is behind: a frame was not recorded",
                            ));
                        }
                        Err(_) => {}
                    }
                }
            }
            Command::StopRecording => self.finish_recording(),
            Command::Edit(edit) => {
                if let Err(e) = self.save_edit(edit) {
                    self.tell(Notice::error(format!("edit not saved: {e}")));
                }
            }
            Command::EnableKeyboardEnhancement => {
                // On the painter's thread, between two screens: an escape sequence written from
                // here could land in the middle of one of the screen's own.
                let events = self.events.clone();
                self.painter.between_screens(Box::new(move || {
                    if let Err(e) = crate::tui::terminal::enable_key_releases() {
                        let warning = format!("cannot enable key releases: {e}");
                        events.send(Event::Notice(Notice::warning(warning)));
                    }
                }));
            }
            Command::RecordEval(report) => {
                if let Err(e) = crate::eval::history::record_eval(&self.workspace, &report) {
                    self.tell(Notice::error(format!(
                        "evaluation not recorded in the history: {e}"
                    )));
                }
            }
        }
    }

    /// Tells the screen on show, through the event channel.
    pub(super) fn tell(&self, notice: Notice) {
        self.events.send(Event::Notice(notice));
    }
}

/// Draws the screen on show into `buf`, reading `app` only (the panes are the images' caches,
/// which live on the painter's thread with it).
pub(super) fn render(
    app: &App,
    (camera, panes): (&mut CameraPane, &mut ReviewPanes),
    buf: &mut Buffer,
) {
    let area = buf.area;
    match &app.screen {
        Screen::Train => crate::tui::screens::train::render(app, area, buf),
        Screen::History(_) => crate::tui::screens::history::render(app, area, buf),
        Screen::Review(review) => crate::tui::review::render::render(review, panes, area, buf),
        Screen::Drive | Screen::Picker(_) => {
            crate::tui::screens::drive::render(app, camera, area, buf);
        }
    }
}

fn review_cursor(app: &App) -> Option<usize> {
    match &app.screen {
        Screen::Review(review) => Some(review.cursor),
        _ => None,
    }
}

//! One drive session: starts the workers, runs the event loop, executes the app's commands
//! (link, recorder, edits, terminal modes) and shuts everything down cleanly.

use std::io::IsTerminal as _;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

use anyhow::{Context as _, bail};
use ratatui::Terminal;
use ratatui::backend::Backend;

use super::app::{App, Command};
use super::event::{self, Event, EventSender, Stamped};
use super::widgets::camera::{CameraPane, Graphics};
use crate::input::keymap::Keymap;
use crate::link::embedded::{EmbeddedConfig, EmbeddedLink};
use crate::link::unity::UnityLink;
use crate::link::{LinkCommand, SimLink};
use crate::recording::{Recorder, SessionInfo};
use crate::sim::simulator::SimConfig;
use crate::sim::track::Track;

/// Which simulator to drive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SimChoice {
    /// The built-in simulator.
    Builtin,
    /// The Unity simulator, which connects to `--listen`.
    Udacity,
}

/// What `pitwall drive` was asked for.
#[derive(Debug, Clone)]
pub struct DriveOptions {
    /// Simulator.
    pub sim: SimChoice,
    /// Track name or file (built-in sim).
    pub track: String,
    /// Where the Unity sim connects.
    pub listen: SocketAddr,
    /// A model to load at start.
    pub model: Option<PathBuf>,
    /// Speed cap, mph.
    pub max_speed_mph: f64,
    /// The model's set speed, mph.
    pub set_speed_mph: f64,
    /// Where sessions are recorded.
    pub workspace: PathBuf,
    /// `--keymap`: a preset name or a file.
    pub keymap: Option<String>,
    /// How camera images are drawn.
    pub graphics: Graphics,
}

mod recording;
mod review;
mod training;

/// Frames drawn per second at most.
const MAX_FPS: f64 = 30.0;

/// Runs the drive screen until the user quits.
pub fn run(options: &DriveOptions) -> anyhow::Result<()> {
    // Everything that can fail on bad input fails here, before the screen changes, and with
    // or without a terminal.
    let keymap = Keymap::for_user(options.keymap.clone())?;
    let track = Track::resolve(&options.track)?;
    if !std::io::stdout().is_terminal() || !std::io::stdin().is_terminal() {
        bail!(
            "the drive screen needs a terminal; headless work has `pitwall record`, `serve` and `train`"
        );
    }
    let camera = camera_pane(options.graphics);
    let mut terminal = super::terminal::enter().context("cannot set up the terminal")?;
    let result = drive(&mut terminal, options, keymap, &track, camera, Inputs::Devices).map(drop);
    super::terminal::restore();
    result
}

fn camera_pane(graphics: Graphics) -> CameraPane {
    use ratatui_image::picker::ProtocolType;
    let protocol = graphics.resolve(|k| std::env::var(k).ok());
    let font = crossterm::terminal::window_size()
        .ok()
        .filter(|w| w.width > 0 && w.columns > 0 && w.rows > 0)
        .map(|w| (w.width / w.columns, w.height / w.rows));
    match (protocol, font) {
        (ProtocolType::Halfblocks, _) | (_, None) => CameraPane::halfblocks(),
        (p, Some(font)) => CameraPane::with_protocol(p, font),
    }
}

/// Where the expert's input comes from.
pub enum Inputs {
    /// The terminal and any gamepads (the drive screen proper).
    Devices,
    /// A script on its own thread, sending events as a user would (benchmarks).
    Scripted(Box<dyn FnOnce(EventSender) + Send>),
}

/// Runs the drive loop on `terminal` until the user (or the script) quits; returns the final
/// state, whose timing samples the benchmark reads.
pub fn drive<B: Backend>(
    terminal: &mut Terminal<B>,
    options: &DriveOptions,
    keymap: Keymap,
    track: &Arc<Track>,
    camera: CameraPane,
    inputs: Inputs,
) -> anyhow::Result<App>
where
    B::Error: Send + Sync + 'static,
{
    let origin = Instant::now();
    let (tx, rx) = channel();
    let events = EventSender::new(tx, origin);
    let stop = Arc::new(AtomicBool::new(false));
    let mut app = App::new(keymap, options.max_speed_mph, options.set_speed_mph);
    let mut loop_state = Loop::new(options, track, events.clone(), camera)?;
    // The first frame goes out before anything that may wait on the terminal.
    loop_state.draw(terminal, &app)?;
    event::spawn_tick(events.clone(), stop.clone())?;
    match inputs {
        Inputs::Devices => {
            loop_state.start_input()?;
            event::spawn_gamepad(events.clone(), stop.clone())?;
        }
        Inputs::Scripted(script) => event::spawn_script(script, events.clone())?,
    }
    if let Some(model) = &options.model {
        loop_state.link.send(LinkCommand::LoadModel(model.clone()));
    }
    let result = loop_state.run(terminal, &mut app, &rx);
    stop.store(true, Ordering::Relaxed);
    if let Some(worker) = loop_state.trainer.take() {
        // Waits for the batch in progress; the checkpoint of the last epoch stays for --resume.
        worker.stop();
    }
    loop_state.stop_input();
    loop_state.finish_recording(&mut app);
    result.map(|()| app)
}

/// The loop's own state: the link, the recorder, the camera cache, draw pacing.
struct Loop {
    link: Box<dyn SimLink>,
    recorder: Option<Recorder>,
    recording_dir: Option<PathBuf>,
    submitted: usize,
    session_info: SessionInfo,
    workspace: PathBuf,
    events: EventSender,
    camera: CameraPane,
    last_draw: Option<Instant>,
    /// The terminal-input thread and its own stop flag (review takes stdin over for a while).
    input: Option<(std::thread::JoinHandle<()>, Arc<AtomicBool>)>,
    /// A session to open in review once the current events are handled.
    pending_review: Option<(PathBuf, usize)>,
    model: Option<PathBuf>,
    /// The track's name or file (the train screen's evaluations run on it).
    track: String,
    /// The training run's thread, while one runs (or until the next starts).
    trainer: Option<crate::tui::training::TrainWorker>,
}

impl Loop {
    fn new(
        options: &DriveOptions,
        track: &Arc<Track>,
        events: EventSender,
        camera: CameraPane,
    ) -> anyhow::Result<Self> {
        let link_events = events.clone();
        let sink = Box::new(move |e| {
            link_events.send(Event::Link(e));
        });
        let (link, simulator, track_name): (Box<dyn SimLink>, &str, Option<String>) = match options
            .sim
        {
            SimChoice::Builtin => {
                let sim =
                    SimConfig { speed_cap_mph: options.max_speed_mph, ..SimConfig::default() };
                let config = EmbeddedConfig {
                    track: track.clone(),
                    sim,
                    set_speed_mph: options.set_speed_mph,
                    origin: events.origin(),
                };
                (Box::new(EmbeddedLink::spawn(config, sink)?), "builtin", Some(track.name.clone()))
            }
            SimChoice::Udacity => {
                let link = UnityLink::spawn(
                    options.listen,
                    options.max_speed_mph,
                    options.set_speed_mph,
                    events.origin(),
                    sink,
                )
                .with_context(|| format!("cannot listen on {}", options.listen))?;
                (Box::new(link), "udacity", None)
            }
        };
        let session_info = SessionInfo {
            pitwall_version: env!("CARGO_PKG_VERSION").into(),
            simulator: simulator.into(),
            track: track_name,
            speed_cap_mph: Some(options.max_speed_mph),
            set_speed_mph: Some(options.set_speed_mph),
            driver: "expert".into(),
            model: options.model.as_ref().map(|m| m.display().to_string()),
            seed: None,
            started_at: String::new(),
            started_unix_ms: 0,
            frame_rate_hz: 10.0,
            cameras: match options.sim {
                SimChoice::Builtin => vec!["center".into(), "left".into(), "right".into()],
                SimChoice::Udacity => vec!["center".into()],
            },
            exported_from: None,
        };
        Ok(Self {
            link,
            recorder: None,
            recording_dir: None,
            submitted: 0,
            session_info,
            workspace: options.workspace.clone(),
            events,
            camera,
            last_draw: None,
            input: None,
            pending_review: None,
            model: options.model.clone(),
            trainer: None,
            track: options.track.clone(),
        })
    }

    fn run<B: Backend>(
        &mut self,
        terminal: &mut Terminal<B>,
        app: &mut App,
        rx: &Receiver<Stamped>,
    ) -> anyhow::Result<()>
    where
        B::Error: Send + Sync + 'static,
    {
        let frame_gap = Duration::from_secs_f64(1.0 / MAX_FPS);
        let mut dirty = true;
        loop {
            let wait = match self.last_draw {
                Some(at) if dirty => frame_gap.saturating_sub(at.elapsed()),
                _ => Duration::from_millis(100),
            };
            match rx.recv_timeout(wait) {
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
            if let Some((path, frame)) = self.pending_review.take() {
                self.review(terminal, app, &path, frame);
                dirty = true;
            }
            if dirty && self.last_draw.is_none_or(|at| at.elapsed() >= frame_gap) {
                let seconds = self.draw(terminal, app)?;
                app.update(self.events.origin().elapsed().as_secs_f64(), Event::Redrawn(seconds));
                dirty = false;
            }
        }
    }

    /// Applies one event and executes its commands; returns whether the screen may have changed.
    fn handle(&mut self, app: &mut App, stamped: Stamped) -> bool {
        let visible = !matches!(stamped.event, Event::Tick);
        let commands = app.update(stamped.t, stamped.event);
        let changed = visible || !commands.is_empty();
        for command in commands {
            self.execute(app, command);
        }
        changed
    }

    fn draw<B: Backend>(&mut self, terminal: &mut Terminal<B>, app: &App) -> anyhow::Result<f64>
    where
        B::Error: Send + Sync + 'static,
    {
        let started = Instant::now();
        let camera = &mut self.camera;
        terminal.draw(|f| {
            let area = f.area();
            if app.train.open {
                super::screens::train::render(app, area, f.buffer_mut());
            } else if app.history.is_some() {
                super::screens::history::render(app, area, f.buffer_mut());
            } else {
                super::screens::drive::render(app, camera, area, f.buffer_mut());
            }
        })?;
        self.last_draw = Some(Instant::now());
        Ok(started.elapsed().as_secs_f64())
    }

    fn execute(&mut self, app: &mut App, command: Command) {
        match command {
            Command::Link(c) => {
                if let LinkCommand::LoadModel(path) = &c {
                    // Review's predictions follow the model the drive screen loaded.
                    self.model = Some(path.clone());
                }
                self.link.send(c);
            }
            Command::OpenTrain { model } => self.open_train(model.as_deref()),
            Command::LoadHistory => {
                let (entries, warnings) = crate::eval::history::read(&self.workspace);
                let rows = crate::eval::history::iterations(&entries);
                self.events.send(Event::History { rows, warnings });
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
                            self.events.send(Event::RecordingError(
                                "the recorder is behind: a frame was not recorded".into(),
                            ));
                        }
                        Err(_) => {}
                    }
                }
            }
            Command::StopRecording => self.finish_recording(app),
            Command::Edit(edit) => {
                if let Err(e) = self.save_edit(edit) {
                    self.events.send(Event::RecordingError(format!("edit not saved: {e}")));
                }
            }
            Command::EnableKeyboardEnhancement => {
                if let Err(e) = super::terminal::enable_key_releases() {
                    self.events
                        .send(Event::RecordingError(format!("cannot enable key releases: {e}")));
                }
            }
            Command::ListSessions => {
                self.events.send(Event::Sessions(super::workspace::list(&self.workspace)));
            }
            Command::Review(path) => self.pending_review = Some((path, 0)),
            Command::ReviewAt(path, frame) => self.pending_review = Some((path, frame)),
            Command::RecordEval(report) => {
                if let Err(e) = crate::eval::history::record_eval(&self.workspace, &report) {
                    self.events.send(Event::RecordingError(format!(
                        "evaluation not recorded in the history: {e}"
                    )));
                }
            }
            Command::Quit => {}
        }
    }

    fn start_input(&mut self) -> std::io::Result<()> {
        let stop = Arc::new(AtomicBool::new(false));
        let handle = event::spawn_terminal_input(self.events.clone(), stop.clone())?;
        self.input = Some((handle, stop));
        Ok(())
    }

    /// Stops the terminal-input thread and waits for it (it polls every 100 ms).
    fn stop_input(&mut self) {
        if let Some((handle, stop)) = self.input.take() {
            stop.store(true, Ordering::Relaxed);
            let _ = handle.join();
        }
    }
}

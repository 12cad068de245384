//! The one loop of the terminal UI, for every screen: it starts the threads that live as long
//! as the program (terminal input, tick, gamepad, the simulator link, the workspace reader),
//! applies each event with the pure [`App::update`], executes the returned commands at once
//! (so the control path never waits for a redraw), hands a snapshot of the state to the
//! painter thread, which draws the screen on show from it and writes it to the terminal (so
//! the loop waits for neither the drawing nor the terminal), and shuts everything down
//! cleanly. `pitwall drive` and `pitwall review` both run it.

use std::io::IsTerminal as _;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::mpsc::channel;
use std::time::Instant;

use anyhow::{Context as _, bail};
use ratatui::Terminal;
use ratatui::backend::Backend;

use super::app::App;
use super::command::Command;
use super::event::{Event, EventSender};
use super::widgets::camera::{CameraPane, Graphics};
use crate::input::keymap::Keymap;
use crate::link::donkey::client::{DonkeyLink, DonkeyLinkConfig};
use crate::link::embedded::{EmbeddedConfig, EmbeddedLink};
use crate::link::unity::UnityLink;
use crate::link::{LinkCommand, SimLink};
use crate::recording::SyncPolicy;
use crate::recording::{SessionDriver, SessionInfo};
use crate::sim::simulator::SimConfig;
use crate::sim::track::Track;

/// Which simulator to drive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SimChoice {
    /// The built-in simulator.
    Builtin,
    /// The Unity simulator, which connects to `--listen`.
    Udacity,
    /// The Donkey simulator (sdsandbox), which pitwall connects to at `--connect`.
    Donkey,
}

/// What `pitwall drive` was asked for.
#[derive(Debug, Clone)]
pub struct DriveOptions {
    /// Simulator.
    pub sim: SimChoice,
    /// Track name or file (built-in sim).
    pub track: String,
    /// The world its cameras see, when not the track's own.
    pub world: Option<crate::sim::world::World>,
    /// Where the Unity sim connects.
    pub listen: SocketAddr,
    /// Where the Donkey sim listens.
    pub connect: String,
    /// The Donkey sim's scene to load (its first when `None`).
    pub scene: Option<String>,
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
    /// When recordings are made durable.
    pub sync: SyncPolicy,
}

impl DriveOptions {
    /// The track, in the world asked for, seeded for the session it may record.
    pub fn track_in_world(&self) -> Result<std::sync::Arc<Track>, crate::sim::track::TrackError> {
        let chosen = crate::recording::clock::session_seed;
        Track::resolve_for_session(&self.track, self.world.as_ref(), None, chosen)
    }

    /// The built-in simulator on `track`, recording into `workspace`, with the command line's
    /// defaults otherwise (30 mph cap, 25 mph set speed, no model, the default keymap, half
    /// blocks): what the benchmarks and tests drive.
    pub fn builtin(track: &str, workspace: PathBuf) -> Self {
        Self {
            sim: SimChoice::Builtin,
            track: track.into(),
            world: None,
            listen: ([127, 0, 0, 1], 4567).into(),
            connect: "127.0.0.1:9091".into(),
            scene: None,
            model: None,
            max_speed_mph: 30.0,
            set_speed_mph: 25.0,
            workspace,
            keymap: None,
            graphics: Graphics::Halfblocks,
            sync: SyncPolicy::default(),
        }
    }
}

mod lifecycle;
mod painter;
mod recording;
mod review;
pub(crate) mod runner;
mod trace;
mod training;
pub mod workspace_reader;

pub use review::{ReviewOptions, review, run_review};
use runner::{Loop, Parts};
pub use trace::{Drawn, KeyWait, TickSeen, Trace, resident_vec, thread_cpu_seconds};

/// Runs the drive screen until the user quits.
pub fn run(options: &DriveOptions) -> anyhow::Result<()> {
    // Everything that can fail on bad input fails here, before the screen changes, and with
    // or without a terminal.
    let keymap = Keymap::for_user(options.keymap.clone())?;
    let track = options.track_in_world()?;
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
pub fn drive<B: Backend + Send>(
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
    drive_traced(terminal, options, keymap, track, camera, inputs, None)
}

/// [`drive`], recording what the loop did into `trace` (tests and benchmarks).
pub fn drive_traced<B: Backend + Send>(
    terminal: &mut Terminal<B>,
    options: &DriveOptions,
    keymap: Keymap,
    track: &Arc<Track>,
    camera: CameraPane,
    inputs: Inputs,
    trace: Option<&mut Trace>,
) -> anyhow::Result<App>
where
    B::Error: Send + Sync + 'static,
{
    let (tx, rx) = channel();
    let events = EventSender::new(tx, Instant::now());
    let app = App::new(keymap, options.max_speed_mph, options.set_speed_mph);
    let (link, session_info) = connect(options, track, &events)?;
    let parts = Parts {
        link: Some(link),
        session_info: Some(session_info),
        workspace: options.workspace.clone(),
        model: options.model.clone(),
        track: options.track.clone(),
        sync: options.sync,
    };
    let first: Vec<Command> =
        options.model.iter().map(|m| Command::Link(LinkCommand::LoadModel(m.clone()))).collect();
    Loop::run(terminal, app, parts, camera, inputs, (events, rx), first, trace)
}

/// The simulator link `options` ask for, and what its recordings say about themselves.
fn connect(
    options: &DriveOptions,
    track: &Arc<Track>,
    events: &EventSender,
) -> anyhow::Result<(Box<dyn SimLink>, SessionInfo)> {
    let link_events = events.clone();
    let sink = Box::new(move |e| {
        link_events.send(Event::Link(e));
    });
    let session = |info: SessionInfo| SessionInfo {
        speed_cap_mph: Some(options.max_speed_mph),
        set_speed_mph: Some(options.set_speed_mph),
        model: options.model.as_ref().map(|m| m.display().to_string()),
        ..info
    };
    match options.sim {
        SimChoice::Builtin => {
            let sim = SimConfig { speed_cap_mph: options.max_speed_mph, ..SimConfig::default() };
            let info =
                SessionInfo::builtin(&track.name, f64::from(sim.frame_hz), SessionDriver::Human)
                    .in_world(&track.world);
            let config = EmbeddedConfig {
                track: track.clone(),
                sim,
                set_speed_mph: options.set_speed_mph,
                origin: events.origin(),
                cores: crate::threads::cores_beside_loop(),
            };
            Ok((Box::new(EmbeddedLink::spawn(config, sink)?), session(info)))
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
            Ok((Box::new(link), session(SessionInfo::udacity(SessionDriver::Human))))
        }
        SimChoice::Donkey => {
            let config = DonkeyLinkConfig {
                connect: options.connect.clone(),
                scene: options.scene.clone(),
                speed_cap_mph: options.max_speed_mph,
                set_speed_mph: options.set_speed_mph,
                origin: events.origin(),
            };
            let link = DonkeyLink::spawn(config, sink)?;
            Ok((Box::new(link), session(SessionInfo::donkey(SessionDriver::Human))))
        }
    }
}

//! What the drive screen's tests share: a fresh app, keys and simulator frames as events, the
//! commands picked out of an update, a model loaded, and the screen drawn into a test buffer.

#![allow(dead_code, unused_imports, reason = "each test binary uses its own subset")]

pub use std::path::PathBuf;

pub use crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};
pub use pitwall::input::Keymap;
pub use pitwall::input::gamepad::{PadAxis, PadButton, PadEvent};
pub use pitwall::link::{DrivenBy, LinkCommand, LinkEvent, LinkFrame, LinkInfo};
pub use pitwall::model::TrainedHeads;
pub use pitwall::model::pilot::{Decision, Prediction};
pub use pitwall::recording::edits::{Edit, FrameRange};
pub use pitwall::recording::{ControlMode, RecorderEvent, RecorderStatus};
pub use pitwall::sim::Controls;
pub use pitwall::sim::camera::Renderer;
pub use pitwall::sim::simulator::{CameraRequest, SimConfig, Simulator};
pub use pitwall::sim::track::Track;
pub use pitwall::tui::app::Recording;
pub use pitwall::tui::control::Mode;
pub use pitwall::tui::event::{Event, Input, WorkspaceEvent};
pub use pitwall::tui::screen::Screen;
pub use pitwall::tui::screens::drive;
pub use pitwall::tui::widgets::camera::CameraPane;
pub use pitwall::tui::{App, Command};
pub use ratatui::Terminal;
pub use ratatui::backend::TestBackend;

/// What the built-in simulator says of itself on the speedway, with this lap length and map.
pub fn speedway_info(
    lap_length_m: f64,
    map: Option<std::sync::Arc<pitwall::sim::track::TrackMap>>,
) -> LinkInfo {
    LinkInfo {
        name: "built-in speedway".into(),
        truth: true,
        controls_sim: true,
        cameras: "center, left, right",
        side_cameras: true,
        lap_length_m: Some(lap_length_m),
        map,
        world: None,
    }
}

pub fn app() -> App {
    let mut app = App::new(Keymap::default_keymap(), 30.0, 25.0);
    app.update(0.0, Event::Link(LinkEvent::Ready(speedway_info(2400.0, None))));
    app.update(0.0, Event::Input(Input::KeyboardEnhancement(false)));
    app
}

pub fn press(code: KeyCode) -> Event {
    Event::Input(Input::Key(KeyEvent::new(code, KeyModifiers::NONE)))
}

pub fn release(code: KeyCode) -> Event {
    Event::Input(Input::Key(KeyEvent::new_with_kind(
        code,
        KeyModifiers::NONE,
        KeyEventKind::Release,
    )))
}

pub fn char_key(c: char) -> Event {
    press(KeyCode::Char(c))
}

/// A real frame of the built-in simulator, `seconds` of the expert's straight-line driving in.
pub fn sim_frame(seconds: f64, by: DrivenBy, executed: Controls) -> LinkFrame {
    let track = Track::builtin("speedway").unwrap();
    let mut sim = Simulator::new(track, SimConfig::default());
    let steps = (seconds * 100.0) as u32;
    for _ in 0..steps {
        sim.step(Controls { throttle: 0.6, ..Controls::default() });
    }
    let frame = sim.frame(&mut Renderer::new(), CameraRequest::CENTER_JPEG);
    LinkFrame {
        frame,
        executed,
        by,
        laps: Vec::new(),
        incidents: Vec::new(),
        practice_tries: Vec::new(),
        current_lap: Some(*sim.race().current_lap()),
        input_latency_s: Some(0.0021),
    }
}

pub fn link_commands(commands: &[Command]) -> Vec<LinkCommand> {
    commands
        .iter()
        .filter_map(|c| match c {
            Command::Link(l) => Some(l.clone()),
            _ => None,
        })
        .collect()
}

pub fn expert_of(commands: &[Command]) -> Option<Controls> {
    link_commands(commands).into_iter().rev().find_map(|c| match c {
        LinkCommand::Expert { controls, .. } => Some(controls),
        _ => None,
    })
}

pub fn load_model(app: &mut App, t: f64) {
    app.update(
        t,
        Event::Link(LinkEvent::ModelLoaded {
            path: PathBuf::from("/m/lap3.safetensors"),
            heads: TrainedHeads::STEERING,
        }),
    );
}

pub fn screen(app: &App, width: u16, height: u16) -> TestBackend {
    let mut terminal = Terminal::new(TestBackend::new(width, height)).unwrap();
    let mut camera = CameraPane::halfblocks();
    terminal.draw(|f| drive::render(app, &mut camera, f.area(), f.buffer_mut())).unwrap();
    terminal.backend().clone()
}

/// The screen's text, row by row.
pub fn text_of(backend: &TestBackend) -> String {
    let buffer = backend.buffer();
    let mut text = String::new();
    for y in 0..buffer.area.height {
        for x in 0..buffer.area.width {
            text.push_str(buffer[(x, y)].symbol());
        }
        text.push('\n');
    }
    text
}

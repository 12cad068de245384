//! The drive screen without a terminal: `App::update` fed synthetic, timed events (input
//! shaping, the manual/autonomous toggle, takeover and hand-back, recording, gamepads), and
//! whole-screen snapshots over ratatui's `TestBackend`. No sleeps: time is an argument.

use std::path::PathBuf;

use crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};
use pitwall::input::Keymap;
use pitwall::input::gamepad::{PadAxis, PadButton, PadEvent};
use pitwall::link::{DrivenBy, LinkCommand, LinkEvent, LinkFrame, LinkInfo};
use pitwall::model::TrainedHeads;
use pitwall::model::pilot::{Decision, Prediction};
use pitwall::recording::edits::{Edit, FrameRange};
use pitwall::recording::{ControlMode, RecorderEvent, RecorderStatus};
use pitwall::sim::Controls;
use pitwall::sim::camera::Renderer;
use pitwall::sim::simulator::{CameraRequest, SimConfig, Simulator};
use pitwall::sim::track::Track;
use pitwall::tui::app::Recording;
use pitwall::tui::control::Mode;
use pitwall::tui::event::{Event, Input, WorkspaceEvent};
use pitwall::tui::screen::Screen;
use pitwall::tui::screens::drive;
use pitwall::tui::widgets::camera::CameraPane;
use pitwall::tui::{App, Command};
use ratatui::Terminal;
use ratatui::backend::TestBackend;

fn app() -> App {
    let mut app = App::new(Keymap::default_keymap(), 30.0, 25.0);
    app.update(
        0.0,
        Event::Link(LinkEvent::Ready(LinkInfo {
            name: "built-in speedway".into(),
            truth: true,
            controls_sim: true,
            cameras: "center, left, right",
            side_cameras: true,
            lap_length_m: Some(2400.0),
        })),
    );
    app.update(0.0, Event::Input(Input::KeyboardEnhancement(false)));
    app
}

fn press(code: KeyCode) -> Event {
    Event::Input(Input::Key(KeyEvent::new(code, KeyModifiers::NONE)))
}

fn release(code: KeyCode) -> Event {
    Event::Input(Input::Key(KeyEvent::new_with_kind(
        code,
        KeyModifiers::NONE,
        KeyEventKind::Release,
    )))
}

fn char_key(c: char) -> Event {
    press(KeyCode::Char(c))
}

/// A real frame of the built-in simulator, `seconds` of the expert's straight-line driving in.
fn sim_frame(seconds: f64, by: DrivenBy, executed: Controls) -> LinkFrame {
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
        current_lap: Some(*sim.race().current_lap()),
        input_latency_s: Some(0.0021),
    }
}

fn link_commands(commands: &[Command]) -> Vec<LinkCommand> {
    commands
        .iter()
        .filter_map(|c| match c {
            Command::Link(l) => Some(l.clone()),
            _ => None,
        })
        .collect()
}

fn expert_of(commands: &[Command]) -> Option<Controls> {
    link_commands(commands).into_iter().rev().find_map(|c| match c {
        LinkCommand::Expert { controls, .. } => Some(controls),
        _ => None,
    })
}

fn load_model(app: &mut App, t: f64) {
    app.update(
        t,
        Event::Link(LinkEvent::ModelLoaded {
            path: PathBuf::from("/m/lap3.safetensors"),
            heads: TrainedHeads::STEERING,
        }),
    );
}

#[test]
fn a_held_key_ramps_the_command_sent_to_the_sim_and_a_released_one_lets_go() {
    let mut app = app();
    let first = app.update(1.0, press(KeyCode::Up));
    let sent = link_commands(&first);
    assert!(
        matches!(sent.first(), Some(LinkCommand::Expert { controls, input_t: Some(t) }) if controls.throttle > 0.0 && *t == 1.0),
        "the press goes out at once, stamped: {sent:?}"
    );
    // Auto-repeat (tmux, xterm): presses every 33 ms after a 0.5 s delay.
    let mut t = 1.5;
    let mut last = 0.0;
    while t < 2.0 {
        app.update(t, press(KeyCode::Up));
        if let Some(c) = expert_of(&app.update(t + 0.01, Event::Tick)) {
            assert!(c.throttle >= last, "throttle only rises while held");
            last = c.throttle;
        }
        t += 0.033;
    }
    assert_eq!(app.control.expert.throttle, 1.0, "1.5/s for a second saturates");
    // Key released (repeats stop): the hold lapses within one repeat hold, then ramps down.
    for i in 1..=60 {
        app.update(2.0 + f64::from(i) * 0.01, Event::Tick);
    }
    assert_eq!(app.control.expert.throttle, 0.0);
}

#[test]
fn with_release_events_a_key_is_held_exactly_until_released() {
    let mut app = app();
    app.update(0.0, Event::Input(Input::KeyboardEnhancement(true)));
    let driving = app.keymap.driving;
    let full_lock_s = 1.0 / driving.steer_rate;
    app.update(1.0, press(KeyCode::Left));
    app.update(1.0 + full_lock_s, Event::Tick);
    assert_eq!(app.control.expert.steering, -1.0, "held to full lock with no repeats");
    app.update(1.0 + full_lock_s, release(KeyCode::Left));
    app.update(1.1 + full_lock_s, Event::Tick);
    let expected = -1.0 + 0.1 * driving.steer_return_rate;
    assert!(
        (app.control.expert.steering - expected).abs() < 1e-6,
        "returns at steer_return_rate: {}",
        app.control.expert.steering
    );
}

#[test]
fn autonomous_needs_a_model() {
    let mut app = app();
    let out = app.update(1.0, char_key(' '));
    assert!(link_commands(&out).is_empty());
    assert_eq!(app.control.mode, Mode::Manual);
    assert!(app.log.back().unwrap().1.contains("no model loaded"));
}

#[test]
fn expert_input_takes_over_at_once_and_hands_back_after_the_quiet_time() {
    let mut app = app();
    load_model(&mut app, 0.5);
    let out = link_commands(&app.update(1.0, char_key(' ')));
    assert_eq!(out, [LinkCommand::DriveBy(DrivenBy::Pilot)]);
    assert_eq!(app.control.mode, Mode::Autonomous);
    let model = Controls { steering: 0.3, throttle: 0.5, brake: 0.0 };
    app.update(
        1.1,
        Event::Link(LinkEvent::Frame(Box::new(sim_frame(1.0, DrivenBy::Pilot, model)))),
    );
    // Ticks while the model drives send nothing that takes over.
    assert!(
        !link_commands(&app.update(1.2, Event::Tick))
            .contains(&LinkCommand::DriveBy(DrivenBy::Expert))
    );

    let out = link_commands(&app.update(2.0, press(KeyCode::Right)));
    assert_eq!(app.control.mode, Mode::Intervening);
    assert!(out.contains(&LinkCommand::DriveBy(DrivenBy::Expert)), "{out:?}");
    let Some(LinkCommand::Expert { controls, .. }) = out.first() else { panic!("{out:?}") };
    assert!(
        controls.steering > 0.3 && controls.throttle > 0.49,
        "continues from the model's command: {controls:?}"
    );
    assert_eq!(app.control.interventions, 1);

    // Quiet for 2 s after the hold lapses (0.55 s): control returns to the model.
    let mut t = 2.0;
    while app.control.mode == Mode::Intervening && t < 10.0 {
        t += 0.01;
        let out = link_commands(&app.update(t, Event::Tick));
        if app.control.mode == Mode::Autonomous {
            assert!(out.contains(&LinkCommand::DriveBy(DrivenBy::Pilot)));
        }
    }
    assert!((t - (2.0 + 0.55 + 2.0)).abs() < 0.02, "handed back at {t}");
    assert!(app.log.back().unwrap().1.contains("handed back"));
}

#[test]
fn the_hand_back_key_ends_an_intervention_and_the_toggle_goes_manual() {
    let mut app = app();
    load_model(&mut app, 0.0);
    app.update(1.0, char_key(' '));
    app.update(1.5, press(KeyCode::Down));
    assert_eq!(app.control.mode, Mode::Intervening);
    assert_eq!(
        link_commands(&app.update(1.6, char_key('h'))),
        [LinkCommand::DriveBy(DrivenBy::Pilot)]
    );
    assert_eq!(app.control.mode, Mode::Autonomous);
    assert_eq!(
        link_commands(&app.update(1.7, char_key(' '))),
        [LinkCommand::DriveBy(DrivenBy::Expert)]
    );
    assert_eq!(app.control.mode, Mode::Manual);
}

#[test]
fn the_stick_is_shaped_and_takes_over_past_the_threshold_and_unplugging_centers_it() {
    let mut app = app();
    load_model(&mut app, 0.0);
    app.update(
        0.1,
        Event::Input(Input::Pad(PadEvent::Connected {
            id: 0,
            name: "Xbox Wireless Controller".into(),
        })),
    );
    app.update(
        1.0,
        Event::Input(Input::Pad(PadEvent::Button {
            id: 0,
            button: PadButton::South,
            pressed: true,
        })),
    );
    assert_eq!(app.control.mode, Mode::Autonomous, "the A button toggles");
    // Inside the deadzone: nothing happens.
    app.update(
        1.1,
        Event::Input(Input::Pad(PadEvent::Axis { id: 0, axis: PadAxis::LeftStickX, value: 0.05 })),
    );
    assert_eq!(app.control.mode, Mode::Autonomous);
    let out = app.update(
        1.2,
        Event::Input(Input::Pad(PadEvent::Axis { id: 0, axis: PadAxis::LeftStickX, value: -0.6 })),
    );
    assert_eq!(app.control.mode, Mode::Intervening);
    let steering = expert_of(&out).unwrap().steering;
    let shaping = app.keymap.axes.steering_shaping;
    assert_eq!(steering, shaping.shape(-0.6));
    assert!(steering > -0.6 && steering < -0.4, "expo softens mid-stick: {steering}");
    let out = app.update(1.3, Event::Input(Input::Pad(PadEvent::Disconnected { id: 0 })));
    assert_eq!(expert_of(&out).unwrap().steering, 0.0, "a pulled pad leaves no stick applied");
    assert!(app.pads.is_empty());
}

#[test]
fn recording_records_who_drove_discards_and_bookmarks_as_edits() {
    let mut app = app();
    let out = app.update(1.0, char_key('r'));
    assert!(
        matches!(
            out.as_slice(),
            [Command::Link(LinkCommand::AllCameras(true)), Command::StartRecording(setup)]
                if setup.cameras == ["center", "left", "right"] && setup.model.is_none()
        ),
        "{out:?}"
    );
    assert_eq!(app.recording, Recording::Starting);
    app.update(
        1.1,
        Event::Workspace(WorkspaceEvent::RecordingStarted(PathBuf::from("recordings/s1"))),
    );
    let frame =
        sim_frame(0.5, DrivenBy::Expert, Controls { steering: -0.2, throttle: 0.7, brake: 0.0 });
    let mut records = Vec::new();
    for i in 0..150 {
        let mut f = frame.clone();
        f.frame.t = 20.0 + f64::from(i) * 0.1;
        f.frame.seq = u64::try_from(i).unwrap();
        for c in app.update(1.2 + f64::from(i) * 0.1, Event::Link(LinkEvent::Frame(Box::new(f)))) {
            if let Command::Record(r) = c {
                records.push(*r);
            }
        }
    }
    assert_eq!(records.len(), 150);
    assert_eq!(records[0].t, 0.0, "recording time starts at the first frame");
    assert!((records[149].t - 14.9).abs() < 1e-9);
    assert_eq!(records[3].control, ControlMode::Manual);
    assert_eq!(records[3].expert, Some(Controls { steering: -0.2, throttle: 0.7, brake: 0.0 }));
    app.update(
        16.0,
        Event::Recorder(RecorderEvent::Progress(RecorderStatus {
            frames: 150,
            bytes: 2_500_000,
            busy_s: 0.1,
            durable_frames: 140,
        })),
    );

    let out = app.update(16.1, char_key('x'));
    // The last 10 s at 10 Hz: frames 50..150 (t 5.0 is exactly 10 s before the last and stays).
    assert!(
        matches!(out.as_slice(), [Command::Edit(Edit::Delete { range })] if *range == FrameRange::new(50, 150)),
        "{out:?}"
    );
    let out = app.update(16.2, char_key('b'));
    assert!(
        matches!(out.as_slice(), [Command::Edit(Edit::Tag { range, tag })] if *range == FrameRange::new(149, 150) && tag == "bookmark"),
        "{out:?}"
    );
    let out = app.update(16.3, char_key('q'));
    assert!(matches!(out.as_slice(), [Command::StopRecording]), "{out:?}");
}

#[test]
fn speed_keys_step_the_cap_and_the_set_speed_within_bounds() {
    let mut app = app();
    assert_eq!(link_commands(&app.update(1.0, char_key('+'))), [LinkCommand::SpeedCap(35.0)]);
    assert_eq!(link_commands(&app.update(1.1, char_key(']'))), [LinkCommand::SetSpeed(30.0)]);
    for i in 0..20 {
        app.update(1.2 + f64::from(i) * 0.01, char_key('-'));
    }
    assert_eq!(app.speed_cap_mph, 5.0, "never below 5 mph");
    assert_eq!(link_commands(&app.update(2.0, char_key('p'))), [LinkCommand::Pause(true)]);
    assert_eq!(link_commands(&app.update(2.1, press(KeyCode::Backspace))), [LinkCommand::ResetCar]);
}

fn screen(app: &App, width: u16, height: u16) -> TestBackend {
    let mut terminal = Terminal::new(TestBackend::new(width, height)).unwrap();
    let mut camera = CameraPane::halfblocks();
    terminal.draw(|f| drive::render(app, &mut camera, f.area(), f.buffer_mut())).unwrap();
    terminal.backend().clone()
}

/// The screen's text, row by row.
fn text_of(backend: &TestBackend) -> String {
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

fn driving(app: &mut App, by: DrivenBy) {
    let executed = Controls { steering: -0.25, throttle: 0.6, brake: 0.0 };
    app.update(2.0, press(KeyCode::Up));
    app.update(2.05, Event::Tick);
    for i in 0..11 {
        let f = sim_frame(3.0, by, executed);
        app.update(2.1 + f64::from(i) * 0.1, Event::Link(LinkEvent::Frame(Box::new(f))));
    }
    app.update(3.1, Event::Redrawn(0.0007));
}

#[test]
fn snapshot_manual_80x24() {
    let mut app = app();
    driving(&mut app, DrivenBy::Expert);
    let s = screen(&app, 80, 24);
    insta::assert_snapshot!("manual_80x24", s);
}

#[test]
fn snapshot_autonomous_and_intervening() {
    let mut app = app();
    load_model(&mut app, 1.0);
    app.update(1.5, char_key(' '));
    driving_as_model(&mut app);
    insta::assert_snapshot!("autonomous_100x30", screen(&app, 100, 30));
    app.update(3.2, press(KeyCode::Left));
    app.update(3.25, Event::Tick);
    insta::assert_snapshot!("intervening_100x30", screen(&app, 100, 30));
}

fn driving_as_model(app: &mut App) {
    let decision = Decision {
        prediction: Prediction { steering: -0.12, throttle: None },
        controls: Controls { steering: -0.12, throttle: 0.55, brake: 0.0 },
    };
    for i in 0..11_u32 {
        let f = sim_frame(3.0, DrivenBy::Pilot, decision.controls);
        app.update(2.1 + f64::from(i) * 0.1, Event::Link(LinkEvent::Frame(Box::new(f))));
        app.update(
            2.12 + f64::from(i) * 0.1,
            Event::Link(LinkEvent::Decision { seq: u64::from(i), decision, latency_s: 0.0061 }),
        );
    }
}

#[test]
fn snapshot_recording_and_disconnected() {
    let mut app = app();
    app.update(1.0, char_key('r'));
    app.update(
        1.1,
        Event::Workspace(WorkspaceEvent::RecordingStarted(PathBuf::from(
            "recordings/2026_12_13_10_00_00_000_speedway",
        ))),
    );
    driving(&mut app, DrivenBy::Expert);
    app.update(
        3.2,
        Event::Recorder(RecorderEvent::Progress(RecorderStatus {
            frames: 11,
            bytes: 187_000,
            busy_s: 0.01,
            durable_frames: 11,
        })),
    );
    insta::assert_snapshot!("recording_80x24", screen(&app, 80, 24));
    app.update(
        3.3,
        Event::Link(LinkEvent::Disconnected("the Unity sim closed the connection".into())),
    );
    insta::assert_snapshot!("disconnected_80x24", screen(&app, 80, 24));
}

#[test]
fn snapshot_help_and_calibration_overlays() {
    let mut app = app();
    app.update(1.0, char_key('?'));
    insta::assert_snapshot!("help_80x24", screen(&app, 80, 24));
    // Every word of every description is on screen whole, on one page or the next.
    let mut seen = String::new();
    for page in 0..6 {
        seen.push_str(&text_of(&screen(&app, 80, 24)));
        seen.push('\n');
        app.update(1.01 + f64::from(page) * 0.001, press(KeyCode::PageDown));
    }
    let words: std::collections::HashSet<&str> =
        seen.split(|c: char| c.is_whitespace() || c == '│').collect();
    for &action in pitwall::input::Action::ALL {
        if app.keymap.bindings_of(action).0.is_empty() {
            continue;
        }
        for word in action.describe().split_whitespace() {
            assert!(words.contains(word), "`{word}` of {action} is not shown whole:\n{seen}");
        }
    }
    app.update(1.1, char_key('?'));
    app.update(
        1.2,
        Event::Input(Input::Pad(PadEvent::Connected {
            id: 0,
            name: "DualSense Wireless Controller".into(),
        })),
    );
    app.update(
        1.3,
        Event::Input(Input::Pad(PadEvent::Axis { id: 0, axis: PadAxis::LeftStickX, value: 0.5 })),
    );
    app.update(
        1.4,
        Event::Input(Input::Pad(PadEvent::Axis { id: 0, axis: PadAxis::RightTrigger, value: 0.8 })),
    );
    app.update(1.5, char_key('c'));
    insta::assert_snapshot!("calibration_80x24", screen(&app, 80, 24));
}

#[test]
fn tab_picks_a_workspace_session_and_opens_it_in_review() {
    use pitwall::workspace::SessionSummary;
    let mut app = app();
    assert!(matches!(app.update(1.0, press(KeyCode::Tab)).as_slice(), [Command::ListSessions]));
    app.update(1.1, Event::Workspace(WorkspaceEvent::Sessions(Vec::new())));
    assert!(
        matches!(app.screen, Screen::Drive) && app.log.back().unwrap().1.contains("no sessions")
    );
    app.update(1.2, press(KeyCode::Tab));
    let session = |name: &str| SessionSummary {
        path: PathBuf::from("recordings").join(name),
        name: name.into(),
        frames: 100,
        revision: 0,
    };
    app.update(1.3, Event::Workspace(WorkspaceEvent::Sessions(vec![session("b"), session("a")])));
    insta::assert_snapshot!("picker_80x24", screen(&app, 80, 24));
    assert!(
        app.update(1.4, press(KeyCode::Left)).is_empty(),
        "the picker holds the keys: no steering"
    );
    app.update(1.5, press(KeyCode::Down));
    let out = app.update(1.6, press(KeyCode::Enter));
    assert!(
        matches!(out.as_slice(), [Command::OpenSession { path, frame: 0 }] if path.ends_with("a")),
        "{out:?}"
    );
    assert!(matches!(app.screen, Screen::Drive));
    // Not while recording: the recording would go on without a driver.
    app.update(2.0, char_key('r'));
    app.update(
        2.1,
        Event::Workspace(WorkspaceEvent::RecordingStarted(PathBuf::from("recordings/c"))),
    );
    assert!(app.update(2.2, press(KeyCode::Tab)).is_empty());
    assert!(app.log.back().unwrap().1.contains("stop recording first"));
}

fn lap_record(time_s: f64, edges: u32) -> pitwall::sim::race::LapRecord {
    pitwall::sim::race::LapRecord {
        time_s,
        edge_excursions: edges,
        edge_time_s: 0.3 * f64::from(edges),
        collisions: 0,
        max_speed_mph: 25.4,
    }
}

#[test]
fn evaluate_runs_the_protocol_live_from_the_next_crossing() {
    let mut app = app();
    assert!(app.update(0.2, char_key('e')).is_empty());
    assert!(app.log.back().unwrap().1.contains("no model loaded"));
    load_model(&mut app, 0.5);
    let out = link_commands(&app.update(1.0, char_key('e')));
    assert_eq!(out, [LinkCommand::DriveBy(DrivenBy::Pilot)]);
    assert_eq!(app.control.mode, Mode::Autonomous);
    let model = Controls { steering: 0.0, throttle: 0.5, brake: 0.0 };
    let mut t = 1.0;
    let mut feed = |app: &mut App, laps: Vec<pitwall::sim::race::LapRecord>| {
        t += 0.1;
        let mut f = sim_frame(0.0, DrivenBy::Pilot, model);
        f.laps = laps;
        app.update(t, Event::Link(LinkEvent::Frame(Box::new(f))))
    };
    // The lap in progress is a warm-up: timing starts at the crossing.
    feed(&mut app, vec![lap_record(130.0, 3)]);
    let mut all = Vec::new();
    for i in 0..5 {
        feed(&mut app, Vec::new());
        all.extend(feed(&mut app, vec![lap_record(90.0 + f64::from(i), u32::from(i == 2))]));
    }
    let report = all.iter().find_map(|c| match c {
        Command::RecordEval(r) => Some(r.clone()),
        _ => None,
    });
    let report = report.expect("the verdict is recorded");
    assert!(report.verdict.pass && !report.verdict.edge_check, "{:?}", report.verdict);
    assert_eq!(report.laps.len(), 5);
    assert_eq!(report.alt_s, Some(92.0), "the warm-up lap is not timed");
    assert_eq!(report.edge_excursions, 1);
    assert_eq!(report.set_speed_mph, Some(25.0));
    assert!(app.evaluation.is_none() && app.control.mode == Mode::Manual);
    assert!(app.log.iter().any(|(_, m)| m.starts_with("evaluation PASS")), "{:?}", app.log);

    // A collision in the second timed lap fails it at once. The run is recorded, so that the
    // failure can be reviewed where it happened.
    assert!(matches!(&app.log.verdict, Some(v) if v.pass && v.text.contains("PASS")), "pinned");
    let out = app.update(20.0, char_key('e'));
    assert!(out.iter().any(|c| matches!(c, Command::StartRecording(_))), "{out:?}");
    assert!(app.log.verdict.is_none(), "a new evaluation clears the last verdict");
    app.update(
        20.05,
        Event::Workspace(WorkspaceEvent::RecordingStarted(PathBuf::from("recordings/eval"))),
    );
    feed(&mut app, vec![lap_record(91.0, 0)]);
    feed(&mut app, vec![lap_record(91.0, 0)]);
    let mut crash = sim_frame(0.0, DrivenBy::Pilot, model);
    if let Some(truth) = crash.frame.truth.as_mut() {
        truth.collision = true;
    }
    let out = app.update(30.0, Event::Link(LinkEvent::Frame(Box::new(crash))));
    let report = out.iter().find_map(|c| match c {
        Command::RecordEval(r) => Some(r.clone()),
        _ => None,
    });
    assert_eq!(report.unwrap().verdict.reason, "collision in lap 2");
    assert!(
        matches!(&app.log.verdict, Some(v) if !v.pass && v.text.contains("collision in lap 2"))
    );
    assert!(app.log.iter().any(|(_, m)| m.starts_with("collision in lap")), "{:?}", app.log);
    assert!(out.iter().any(|c| matches!(c, Command::StopRecording)), "{out:?}");
    // Frames 0 and 1 were the warm-up and the first timed lap; the crash is frame 2.
    assert_eq!(app.failed_eval, Some((PathBuf::from("recordings/eval"), 2)));
    let out = app.update(31.0, char_key('F'));
    assert!(
        matches!(out.as_slice(), [Command::OpenSession { path, frame: 2 }] if path.ends_with("eval")),
        "{out:?}"
    );
}

#[test]
fn interventions_are_recorded_with_both_commands_and_tagged_with_the_seconds_before() {
    let mut app = app();
    load_model(&mut app, 0.1);
    app.update(0.2, char_key('r'));
    app.update(
        0.3,
        Event::Workspace(WorkspaceEvent::RecordingStarted(PathBuf::from("recordings/s"))),
    );
    app.update(0.4, char_key(' '));
    let decision = Decision {
        prediction: Prediction { steering: 0.2, throttle: None },
        controls: Controls { steering: 0.2, throttle: 0.5, brake: 0.0 },
    };
    let mut records = Vec::new();
    let mut tags = Vec::new();
    let mut t = 1.0;
    for i in 0..80 {
        t += 0.1;
        if i == 50 {
            tags.extend(edits_of(&app.update(t, press(KeyCode::Left))));
        }
        let by =
            if app.control.mode == Mode::Intervening { DrivenBy::Expert } else { DrivenBy::Pilot };
        let executed = if by == DrivenBy::Pilot { decision.controls } else { app.control.expert };
        let mut f = sim_frame(0.0, by, executed);
        f.frame.t = t;
        for c in app.update(t, Event::Link(LinkEvent::Frame(Box::new(f)))) {
            match c {
                Command::Record(r) => records.push(*r),
                Command::Edit(e) => tags.push(e),
                _ => {}
            }
        }
        app.update(
            t + 0.01,
            Event::Link(LinkEvent::Decision { seq: i, decision, latency_s: 0.005 }),
        );
        for k in 1..10 {
            tags.extend(edits_of(&app.update(t + f64::from(k) * 0.01, Event::Tick)));
        }
    }
    let intervening: Vec<_> =
        records.iter().filter(|r| r.control == ControlMode::Intervention).collect();
    assert!(!intervening.is_empty());
    for r in &intervening {
        assert!(r.expert.is_some(), "the expert's command is the label");
        assert_eq!(r.model.map(|m| m.steering), Some(0.2), "the policy's prediction beside it");
        assert_eq!(r.intervention, Some(1), "the intervention's id on every frame of it");
    }
    assert!(
        records
            .iter()
            .filter(|r| r.control != ControlMode::Intervention)
            .all(|r| r.intervention.is_none())
    );
    assert!(
        records[..50].iter().all(|r| r.control == ControlMode::Autonomous && r.expert.is_none())
    );
    let [Edit::Tag { range: before, tag: t1 }, Edit::Tag { range: during, tag: t2 }] =
        tags.as_slice()
    else {
        panic!("{tags:?}")
    };
    assert_eq!((t1.as_str(), t2.as_str()), ("before-intervention-1", "intervention-1"));
    assert_eq!(*before, FrameRange::new(20, 50), "the 3 s before the takeover");
    assert_eq!(during.start, 50);
    assert_eq!(during.len(), intervening.len(), "the tag covers exactly the intervention's frames");
}

fn edits_of(commands: &[Command]) -> Vec<Edit> {
    commands
        .iter()
        .filter_map(|c| match c {
            Command::Edit(e) => Some(e.clone()),
            _ => None,
        })
        .collect()
}

#[test]
fn an_evaluation_recording_says_which_model_drove_at_what_cap_with_which_camera() {
    let mut app = app();
    load_model(&mut app, 0.5);
    // `L` loads the model the last training wrote; the link answers with ModelLoaded.
    app.update(
        1.1,
        Event::Link(LinkEvent::ModelLoaded {
            path: PathBuf::from("/w/models/trained-2.safetensors"),
            heads: TrainedHeads::STEERING,
        }),
    );
    for i in 0..6 {
        app.update(1.2 + f64::from(i) * 0.01, char_key('+'));
    }
    assert_eq!(app.speed_cap_mph, 60.0);
    let out = app.update(2.0, char_key('e'));
    let setup = out
        .iter()
        .find_map(|c| match c {
            Command::StartRecording(setup) => Some(setup.clone()),
            _ => None,
        })
        .expect("the evaluation records");
    assert_eq!(setup.model.as_deref(), Some("/w/models/trained-2.safetensors"));
    assert_eq!(setup.speed_cap_mph, 60.0);
    assert_eq!(setup.set_speed_mph, Some(25.0), "a steering-only model holds the set speed");
    assert_eq!(setup.cameras, ["center"], "evaluations record the center camera only");
}

#[test]
fn a_takeover_keeps_the_cruise_speed_until_a_pedal_is_touched() {
    let mut app = app();
    load_model(&mut app, 0.5);
    for i in 0..7 {
        app.update(0.6 + f64::from(i) * 0.01, char_key(']'));
    }
    assert_eq!(app.set_speed_mph, 60.0);
    app.update(1.0, char_key(' '));
    let model = Controls { steering: 0.0, throttle: 0.6, brake: 0.0 };
    let mut f = sim_frame(0.0, DrivenBy::Pilot, model);
    f.frame.speed_mph = 58.0;
    app.update(1.1, Event::Link(LinkEvent::Frame(Box::new(f))));
    // Steering takes over; the link holds the cruise control's 60 mph.
    let out = link_commands(&app.update(1.2, press(KeyCode::Left)));
    assert_eq!(app.control.mode, Mode::Intervening);
    assert!(out.contains(&LinkCommand::HoldSpeed(Some(60.0))), "{out:?}");
    // Throttle or brake gives the pedals back.
    let out = link_commands(&app.update(1.5, press(KeyCode::Down)));
    assert!(out.contains(&LinkCommand::HoldSpeed(None)), "{out:?}");
}

/// An evaluation started while the expert drove gives the car back to the expert, at the speed
/// it had, when aborted.
#[test]
fn an_aborted_evaluation_returns_the_car_to_the_expert_at_speed() {
    let model = Controls { steering: 0.0, throttle: 0.6, brake: 0.0 };
    let mut app = app();
    load_model(&mut app, 0.5);
    app.update(1.0, char_key('e'));
    let mut f = sim_frame(0.0, DrivenBy::Pilot, model);
    f.frame.speed_mph = 47.0;
    app.update(1.1, Event::Link(LinkEvent::Frame(Box::new(f))));
    let out = link_commands(&app.update(2.0, char_key('e')));
    assert_eq!(app.control.mode, Mode::Manual);
    assert_eq!(out, [LinkCommand::DriveBy(DrivenBy::Expert), LinkCommand::HoldSpeed(Some(47.0))]);
}

#[test]
fn the_event_log_logs_collisions_and_edges_and_scrolls_back_to_them() {
    let mut app = app();
    let mut crash = sim_frame(2.0, DrivenBy::Expert, Controls::default());
    if let Some(truth) = crash.frame.truth.as_mut() {
        truth.collision = true;
    }
    app.update(1.0, Event::Link(LinkEvent::Frame(Box::new(crash))));
    let mut edge = sim_frame(2.1, DrivenBy::Expert, Controls::default());
    if let Some(truth) = edge.frame.truth.as_mut() {
        truth.off_edge = true;
    }
    app.update(1.1, Event::Link(LinkEvent::Frame(Box::new(edge))));
    assert!(app.log.iter().any(|(_, m)| m.starts_with("collision in lap 1")), "{:?}", app.log);
    assert!(app.log.iter().any(|(_, m)| m.starts_with("edge excursion")), "{:?}", app.log);
    // The log is stamped on the simulator's clock.
    let (at, _) = app.log.iter().find(|(_, m)| m.starts_with("collision")).unwrap();
    assert!((at - 2.0).abs() < 0.05, "sim time {at}");
    for i in 0..20 {
        app.update(2.0 + f64::from(i) * 0.01, char_key('b'));
    }
    assert!(!text_of(&screen(&app, 80, 24)).contains("collision in lap"), "scrolled off");
    let mut shown = false;
    for i in 0..6 {
        app.update(3.0 + f64::from(i) * 0.01, press(KeyCode::PageUp));
        if text_of(&screen(&app, 80, 24)).contains("collision in lap 1") {
            shown = true;
            break;
        }
    }
    assert!(shown && app.log.scroll > 0, "page up scrolls back to the collision");
    assert!(text_of(&screen(&app, 80, 24)).contains("newer below"));
    // A new line does not move a log scrolled back; page down returns to the latest.
    let before = app.log.scroll;
    app.update(4.0, char_key('b'));
    assert_eq!(app.log.scroll, before + 1);
    for i in 0..10 {
        app.update(4.1 + f64::from(i) * 0.01, press(KeyCode::PageDown));
    }
    assert_eq!(app.log.scroll, 0);
}

/// `k` right after letting go of Up (which a repeat-only terminal still counts as held for a
/// moment) holds the speed, and a later pedal gives it back, saying so.
#[test]
fn hold_speed_takes_the_feet_off_the_pedals_until_one_is_pressed() {
    let mut app = app();
    let mut f = sim_frame(0.0, DrivenBy::Expert, Controls::default());
    f.frame.speed_mph = 30.0;
    app.update(0.5, Event::Link(LinkEvent::Frame(Box::new(f))));
    app.update(1.0, press(KeyCode::Up));
    let out = link_commands(&app.update(1.05, char_key('k')));
    assert!(out.contains(&LinkCommand::HoldSpeed(Some(30.0))), "{out:?}");
    let out = link_commands(&app.update(1.1, Event::Tick));
    assert!(!out.contains(&LinkCommand::HoldSpeed(None)), "the released Up key lets it be");
    assert_eq!(app.control.hold_mph, Some(30.0));
    let out = link_commands(&app.update(3.0, press(KeyCode::Down)));
    assert!(out.contains(&LinkCommand::HoldSpeed(None)), "{out:?}");
    assert!(app.log.back().unwrap().1.contains("speed hold off"), "{:?}", app.log);
}

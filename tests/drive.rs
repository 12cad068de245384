//! The drive screen without a terminal: `App::update` fed synthetic, timed events (input
//! shaping, the manual/autonomous toggle, takeover and hand-back, recording, gamepads, the
//! session picker), and whole-screen snapshots over ratatui's `TestBackend`. No sleeps: time is
//! an argument. The model's side (evaluations, interventions, speed holds) is in
//! `drive_model.rs`.

mod drive_support;

use drive_support::*;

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

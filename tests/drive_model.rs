//! The drive screen with a model: live evaluations, interventions and their tags, the cruise
//! speed across a takeover, the speed hold, and the event log's incident lines, all through
//! `App::update` with timed events.

mod drive_support;

use drive_support::*;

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

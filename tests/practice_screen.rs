//! Practice on the drive screen, through the pure update: `n` picks a failure, `P` hands the
//! car to the model at the state before it with the recording on, each try the link ends tags
//! its frames `practice-N`, and `P` again stops, closing the recording practice opened.

mod drive_support;

use drive_support::*;
use pitwall::sim::practice::{TryEnd, TryOutcome};
use pitwall::sim::race::{Incident, IncidentKind};

/// A frame reporting a collision 100 m into the lap, with the state of the first frame of
/// the drive as the state before it.
fn failing_frame() -> LinkFrame {
    let track = Track::builtin("speedway").unwrap();
    let before = Simulator::new(track.clone(), SimConfig::default()).snapshot();
    let mut frame = sim_frame(4.0, DrivenBy::Pilot, Controls::default());
    if let Some(truth) = frame.frame.truth.as_mut() {
        truth.collision = true;
    }
    frame.incidents = vec![Incident {
        kind: IncidentKind::Collision,
        lap: 1,
        s_m: 100.0,
        segment: track.segment_at(100.0),
        t_s: 4.0,
        before: Some(before),
    }];
    frame
}

fn frame_event(frame: LinkFrame) -> Event {
    Event::Link(LinkEvent::Frame(Box::new(frame)))
}

fn tags(out: &[Command]) -> Vec<(FrameRange, String)> {
    out.iter()
        .filter_map(|c| match c {
            Command::Edit(Edit::Tag { range, tag }) => Some((*range, tag.clone())),
            _ => None,
        })
        .collect()
}

fn records(out: &[Command]) -> usize {
    out.iter().filter(|c| matches!(c, Command::Record(_))).count()
}

#[test]
fn p_practises_the_failure_and_tags_each_try_until_p_stops() {
    let mut app = app();
    assert!(app.update(0.5, char_key('P')).is_empty());
    assert!(app.log.iter().any(|(_, m)| m.contains("no model loaded")), "{:?}", app.log);
    load_model(&mut app, 0.5);
    app.update(1.0, char_key('P'));
    assert!(app.log.iter().any(|(_, m)| m.starts_with("no failure to practise")), "{:?}", app.log);

    app.update(4.0, frame_event(failing_frame()));
    assert!(app.log.iter().any(|(_, m)| m.starts_with("collision in lap 1") && m.contains("(#1)")));
    app.update(4.1, char_key('n'));
    assert_eq!(app.selected_failure, Some(1));
    let picked = app.log.iter().any(|(_, m)| m.starts_with("#1: collision in lap 1 at 100 m"));
    assert!(picked, "{:?}", app.log);

    let out = app.update(5.0, char_key('P'));
    assert!(out.iter().any(|c| matches!(c, Command::StartRecording(_))), "{out:?}");
    let link = link_commands(&out);
    assert!(
        link.contains(&LinkCommand::AllCameras(true))
            && link.contains(&LinkCommand::DriveBy(DrivenBy::Pilot))
    );
    let stretch = link.iter().find_map(|c| match c {
        LinkCommand::Practice(Some(s)) => Some(*s),
        _ => None,
    });
    let stretch = stretch.expect("the link is told to practise");
    assert_eq!(stretch.failure.id, 1);
    assert_eq!(Some(stretch.start), failing_frame().incidents[0].before);
    assert!((stretch.length_m - 150.0).abs() < 1e-6, "from 0 m to 50 m past 100 m");
    assert_eq!(app.control.mode, Mode::Autonomous);
    // Evaluating or resetting would pull the car off the stretch.
    assert!(app.update(5.1, char_key('e')).is_empty());

    app.update(5.2, Event::Workspace(WorkspaceEvent::RecordingStarted(PathBuf::from("rec/p"))));
    for k in 0..3 {
        let out = app.update(
            5.3 + 0.1 * f64::from(k),
            frame_event(sim_frame(0.1, DrivenBy::Pilot, Controls::default())),
        );
        assert_eq!(records(&out), 1);
    }
    // The link ended the first try (a collision) and put the car back: this frame is the
    // second try's first.
    let mut back = sim_frame(0.1, DrivenBy::Pilot, Controls::default());
    back.practice_tries = vec![TryEnd { failure: 1, attempt: 1, outcome: TryOutcome::Collided }];
    let out = app.update(6.0, frame_event(back));
    assert_eq!(tags(&out), vec![(FrameRange::new(0, 3), "practice-1".to_owned())]);
    assert_eq!(records(&out), 1);
    assert!(app.log.iter().any(|(_, m)| m.starts_with("try 1: collided (0 of 1 cleared)")));
    app.update(6.1, frame_event(sim_frame(0.1, DrivenBy::Pilot, Controls::default())));

    let out = app.update(7.0, char_key('P'));
    assert_eq!(tags(&out), vec![(FrameRange::new(3, 5), "practice-1".to_owned())]);
    let link = link_commands(&out);
    assert!(
        link.contains(&LinkCommand::Practice(None))
            && link.contains(&LinkCommand::DriveBy(DrivenBy::Expert))
    );
    let stop = out.iter().position(|c| matches!(c, Command::StopRecording)).expect("closed");
    let tag = out.iter().position(|c| matches!(c, Command::Edit(_))).unwrap();
    assert!(tag < stop, "the tag is written before the recording closes: {out:?}");
    assert!(app.practice.is_none() && app.control.mode == Mode::Manual);
    assert!(
        app.log.iter().any(|(_, m)| m.starts_with("practice of #1 stopped: 1 tries, 0 cleared"))
    );
}

#[test]
fn practice_needs_the_built_in_simulator() {
    let mut app = App::new(Keymap::default_keymap(), 30.0, 25.0);
    let unity = LinkInfo {
        name: "Unity (127.0.0.1:4567)".into(),
        truth: false,
        controls_sim: false,
        cameras: "center",
        side_cameras: false,
        lap_length_m: None,
        map: None,
        world: None,
    };
    app.update(0.0, Event::Link(LinkEvent::Ready(unity)));
    load_model(&mut app, 0.1);
    assert!(app.update(1.0, char_key('P')).is_empty());
    assert!(app.log.iter().any(|(_, m)| m.contains("practice needs the built-in simulator")));
}

#[test]
fn past_evaluations_failures_are_on_the_map_and_can_be_practised() {
    let track = Track::builtin("speedway").unwrap();
    let map = std::sync::Arc::new(pitwall::sim::track::TrackMap::of(&track));
    let mut app = App::new(Keymap::default_keymap(), 30.0, 25.0);
    let out =
        app.update(0.0, Event::Link(LinkEvent::Ready(speedway_info(track.length(), Some(map)))));
    assert!(
        out.iter().any(|c| matches!(c, Command::LoadPastIncidents(t) if t == "speedway")),
        "{out:?}"
    );
    load_model(&mut app, 0.1);
    let past = failing_frame().incidents;
    let other = WorkspaceEvent::PastIncidents { track: "lake".into(), incidents: past.clone() };
    app.update(0.2, Event::Workspace(other));
    assert!(app.incidents.is_empty(), "another track's are not this map's");
    app.update(
        0.3,
        Event::Workspace(WorkspaceEvent::PastIncidents {
            track: "speedway".into(),
            incidents: past,
        }),
    );
    assert_eq!(app.incidents.len(), 1);
    assert!(
        app.log.iter().any(|(_, m)| m.starts_with("1 incidents of past evaluations on speedway"))
    );
    let out = app.update(1.0, char_key('P'));
    let practised = link_commands(&out)
        .into_iter()
        .any(|c| matches!(c, LinkCommand::Practice(Some(s)) if s.failure.id == 1));
    assert!(practised, "{out:?}");
}

//! The review screen without a terminal: `ReviewApp::update` for every navigation, selection
//! and edit command (each edit leaves as a journal command), the real loop with its journal
//! over a scripted session of keys (edits, undo, redo, a restart), and snapshots over
//! `TestBackend`, missing and corrupt images included.

mod common;

use std::path::Path;
use std::sync::Arc;

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use pitwall::input::Keymap;
use pitwall::recording::edits::{Edit, FrameRange, Labels, Smoothing};
use pitwall::recording::reader::Session;
use pitwall::tui::Inputs;
use pitwall::tui::event::{Event, EventSender, Input, ReviewEvent};
use pitwall::tui::review::loader::{ImageSlot, LoadedFrame, load};
use pitwall::tui::review::render::{ReviewPanes, render};
use pitwall::tui::review::{ReviewApp, ReviewCommand};
use pitwall::tui::session::review;
use ratatui::Terminal;
use ratatui::backend::TestBackend;

fn session(frames: u64) -> (tempfile::TempDir, Arc<Session>) {
    let dir = tempfile::tempdir().unwrap();
    common::write_session(&dir.path().join("s"), frames);
    let session = Session::open(dir.path().join("s")).unwrap();
    (dir, Arc::new(session))
}

fn app(frames: u64) -> (tempfile::TempDir, ReviewApp) {
    let (dir, session) = session(frames);
    (dir, ReviewApp::new(Keymap::default_keymap(), session, None, None))
}

fn key(code: KeyCode) -> Event {
    Event::Input(Input::Key(KeyEvent::new(code, KeyModifiers::NONE)))
}

fn ch(c: char) -> Event {
    key(KeyCode::Char(c))
}

/// Types keys into the app; returns every command.
fn keys(app: &mut ReviewApp, events: impl IntoIterator<Item = Event>) -> Vec<ReviewCommand> {
    let mut out = Vec::new();
    for e in events {
        out.extend(app.update(app.now, e));
    }
    out
}

fn typed(text: &str) -> Vec<Event> {
    text.chars().map(ch).chain([key(KeyCode::Enter)]).collect()
}

fn edits(commands: &[ReviewCommand]) -> Vec<Edit> {
    commands
        .iter()
        .filter_map(|c| match c {
            ReviewCommand::Edit(e) => Some(e.clone()),
            _ => None,
        })
        .collect()
}

/// Selects frames 10..=19 with mark in and out.
fn select_10_to_19(app: &mut ReviewApp) {
    let mut events = vec![key(KeyCode::Up), ch('i')];
    events.extend((0..9).map(|_| key(KeyCode::Right)));
    events.push(ch('o'));
    keys(app, events);
    assert_eq!(app.selection(), Some(FrameRange::new(10, 20)));
}

#[test]
fn navigation_steps_jumps_goes_to_and_loads_the_cursor_first() {
    let (_dir, mut app) = app(400);
    let out = keys(&mut app, [key(KeyCode::Right)]);
    assert_eq!(app.cursor, 1);
    let Some(ReviewCommand::Load(requests)) = out.first() else { panic!("{out:?}") };
    assert_eq!(requests[0].index, 1, "the frame on screen comes first");
    assert!(
        requests.len() > 10 && requests.windows(2).all(|w| w[1].index == w[0].index + 1),
        "then prefetch ahead"
    );
    keys(&mut app, [key(KeyCode::Up)]);
    assert_eq!(app.cursor, 11, "one second at 10 Hz");
    keys(&mut app, [key(KeyCode::PageUp)]);
    assert_eq!(app.cursor, 111);
    let out = keys(&mut app, [key(KeyCode::Left)]);
    let Some(ReviewCommand::Load(requests)) = out.first() else { panic!("{out:?}") };
    assert!(
        requests.windows(2).all(|w| w[1].index < w[0].index),
        "prefetch follows the direction of travel"
    );
    keys(&mut app, [ch('g')].into_iter().chain(typed("250")));
    assert_eq!(app.cursor, 250);
    keys(&mut app, [ch('g')].into_iter().chain(typed("3.5s")));
    assert_eq!(app.cursor, 35);
    keys(&mut app, [ch('g')].into_iter().chain(typed("0:12")));
    assert_eq!(app.cursor, 120);
    keys(&mut app, [ch('g')].into_iter().chain(typed("soon")));
    assert_eq!(app.cursor, 120);
    assert!(app.log.back().unwrap().1.contains("not a frame number"));
    keys(&mut app, [key(KeyCode::PageDown), key(KeyCode::PageDown)]);
    assert_eq!(app.cursor, 0, "clamped at the start");
}

#[test]
fn event_jumps_go_to_each_kind() {
    let (_dir, mut app) = app(200);
    // The synthetic drive: off the edge on every 11th frame, a lap every 40 frames.
    keys(&mut app, [ch('k'), ch('k'), ch('k')]);
    assert_eq!(app.event_kind.name(), "edge excursion");
    keys(&mut app, [ch('n')]);
    assert_eq!(app.cursor, 11);
    keys(&mut app, [ch('n'), ch('n')]);
    assert_eq!(app.cursor, 33);
    keys(&mut app, [ch('N')]);
    assert_eq!(app.cursor, 22);
    keys(&mut app, [ch('k'), ch('k'), ch('k'), ch('k'), ch('k'), ch('k')]);
    assert_eq!(app.event_kind.name(), "lap");
    keys(&mut app, [ch('n')]);
    assert_eq!(app.cursor, 40);
}

#[test]
fn every_selection_edit_becomes_a_journal_command() {
    let (_dir, mut app) = app(100);
    assert!(edits(&keys(&mut app, [ch('x')])).is_empty(), "nothing selected");
    assert!(app.log.back().unwrap().1.contains("select frames first"));
    select_10_to_19(&mut app);
    let r = FrameRange::new(10, 20);
    let steering = Labels::Steering;
    let cases: Vec<(Vec<Event>, Edit)> = vec![
        (vec![ch('x')], Edit::Delete { range: r }),
        (vec![ch('X')], Edit::Restore { range: r }),
        (
            [ch('t')].into_iter().chain(typed("wobble")).collect(),
            Edit::Tag { range: r, tag: "wobble".into() },
        ),
        (
            [ch('s')].into_iter().chain(typed("0.1")).collect(),
            Edit::Set { range: r, labels: steering, value: 0.1 },
        ),
        (
            [ch('*')].into_iter().chain(typed("0.5")).collect(),
            Edit::Scale { range: r, labels: steering, factor: 0.5 },
        ),
        (
            [ch('a')].into_iter().chain(typed("-0.2")).collect(),
            Edit::Offset { range: r, labels: steering, delta: -0.2 },
        ),
        (
            [ch('m')].into_iter().chain(typed("5")).collect(),
            Edit::Smooth {
                range: r,
                labels: steering,
                smoothing: Smoothing::MovingAverage { window: 5 },
            },
        ),
        (
            [ch('m')].into_iter().chain(typed("g2.5")).collect(),
            Edit::Smooth {
                range: r,
                labels: steering,
                smoothing: Smoothing::Gaussian { sigma: 2.5 },
            },
        ),
        (vec![ch('e')], Edit::Interpolate { range: r, labels: steering }),
        (
            [ch('>')].into_iter().chain(typed("-3")).collect(),
            Edit::Shift { range: r, labels: steering, frames: -3 },
        ),
        (
            [ch('l'), ch('s')].into_iter().chain(typed("0.7")).collect(),
            Edit::Set { range: r, labels: Labels::Throttle, value: 0.7 },
        ),
    ];
    for (events, expected) in cases {
        let out = edits(&keys(&mut app, events));
        assert_eq!(out, [expected]);
    }
    assert!(
        edits(&keys(&mut app, [ch('s')].into_iter().chain(typed("lots")))).is_empty(),
        "bad values are refused"
    );
    assert!(
        edits(&keys(&mut app, [ch('s'), ch('9'), key(KeyCode::Esc)])).is_empty(),
        "esc cancels a prompt"
    );
    assert_eq!(keys(&mut app, [ch('u')]), [ReviewCommand::Undo]);
    assert_eq!(
        keys(
            &mut app,
            [Event::Input(Input::Key(KeyEvent::new(KeyCode::Char('r'), KeyModifiers::CONTROL)))]
        ),
        [ReviewCommand::Redo]
    );
    keys(&mut app, [key(KeyCode::Esc)]);
    assert_eq!(app.selection(), None);
}

#[test]
fn playback_runs_at_1x_2x_4x_and_backwards_on_the_frame_clock() {
    let (_dir, mut app) = app(600);
    app.update(0.0, ch(' '));
    for i in 1..=100 {
        app.update(f64::from(i) * 0.01, Event::Tick);
    }
    assert_eq!(app.cursor, 10, "one second at 1x");
    app.update(1.0, ch('+'));
    app.update(1.0, ch('+'));
    for i in 1..=100 {
        app.update(1.0 + f64::from(i) * 0.01, Event::Tick);
    }
    assert_eq!(app.cursor, 50, "one second at 4x");
    app.update(2.0, ch('b'));
    for i in 1..=50 {
        app.update(2.0 + f64::from(i) * 0.01, Event::Tick);
    }
    assert_eq!(app.cursor, 30, "half a second backwards at 4x");
    app.update(2.5, ch(' '));
    app.update(3.0, Event::Tick);
    assert_eq!(app.cursor, 30, "paused");
}

#[test]
fn overdub_records_the_drivers_new_steering_frame_by_frame() {
    let (_dir, mut app) = app(100);
    select_10_to_19(&mut app);
    let t0 = app.now;
    app.update(t0, ch('w'));
    assert!(app.overdub.is_some() && app.playback.is_some());
    assert_eq!(app.cursor, 10);
    // Hold right (the drive keymap's steer key) through the selection, as auto-repeats.
    let mut out = Vec::new();
    let mut t = t0;
    while app.overdub.is_some() && t < t0 + 3.0 {
        t += 0.01;
        if ((t - t0) * 100.0).round() as i64 % 3 == 0 {
            out.extend(app.update(t, key(KeyCode::Right)));
        }
        out.extend(app.update(t, Event::Tick));
    }
    let edits = edits(&out);
    let [Edit::Overdub { range, steering: Some(values), throttle: None }] = edits.as_slice() else {
        panic!("{edits:?}")
    };
    assert_eq!(*range, FrameRange::new(10, 20));
    assert_eq!(values.len(), 10);
    // Ten frames, 0.9 s of holding after the first: a steer_rate ramp.
    let ramp = 0.9 * app.keymap.driving.steer_rate;
    assert!(
        values.windows(2).all(|w| w[1] >= w[0]) && values[9] - values[0] > 0.9 * ramp,
        "the held key ramps at steer_rate: {values:?}"
    );
}

fn snapshot(app: &ReviewApp, w: u16, h: u16) -> TestBackend {
    let mut terminal = Terminal::new(TestBackend::new(w, h)).unwrap();
    let mut panes = ReviewPanes::default();
    terminal.draw(|f| render(app, &mut panes, f.area(), f.buffer_mut())).unwrap();
    terminal.backend().clone()
}

fn load_cursor(app: &mut ReviewApp) {
    let f = &app.session.frames[app.cursor];
    let images = f.images.clone().map(|i| load(i.map(|i| (i.path, i.present)).as_ref()));
    app.update(
        app.now,
        Event::Review(ReviewEvent::FrameImages(Box::new(LoadedFrame {
            index: app.cursor,
            images,
        }))),
    );
}

#[test]
fn snapshots_of_cursor_selection_edits_marks_and_a_narrow_terminal() {
    let (dir, session) = session(300);
    // Two edits already journalled: a deleted stretch and a relabelled one.
    let mut s = Session::open(dir.path().join("s")).unwrap();
    s.edit(Edit::Delete { range: FrameRange::new(40, 60) }).unwrap();
    s.edit(Edit::Set { range: FrameRange::new(70, 80), labels: Labels::Steering, value: 0.3 })
        .unwrap();
    let session = Arc::new(Session::open(session.dir.clone()).unwrap());
    let mut app =
        ReviewApp::new(Keymap::default_keymap(), session, Some("set 0.3 on 70..80".into()), None);
    keys(&mut app, [ch('g')].into_iter().chain(typed("45")));
    keys(&mut app, [ch('i'), key(KeyCode::Up), ch('o')]);
    load_cursor(&mut app);
    insta::assert_snapshot!("review_80x24", snapshot(&app, 80, 24));
    insta::assert_snapshot!("review_120x36", snapshot(&app, 120, 36));
    keys(&mut app, [ch('d')]);
    insta::assert_snapshot!("review_diagnostics", snapshot(&app, 80, 24));
}

#[test]
fn a_missing_image_and_a_corrupt_jpeg_show_on_their_frame_only() {
    let (dir, _) = session(30);
    let s = Session::open(dir.path().join("s")).unwrap();
    let missing = s.frames[3].images[0].clone().unwrap().path;
    let corrupt = s.frames[4].images[0].clone().unwrap().path;
    std::fs::remove_file(&missing).unwrap();
    std::fs::write(&corrupt, b"\xff\xd8 not really a jpeg").unwrap();
    let session = Arc::new(Session::open(dir.path().join("s")).unwrap());
    assert!(session.warnings.iter().any(|w| w.contains("missing")), "{:?}", session.warnings);
    let mut app = ReviewApp::new(Keymap::default_keymap(), session, None, None);
    for (frame, expect) in [(3, "is missing"), (4, "not a readable JPEG"), (5, "")] {
        keys(&mut app, [ch('g')].into_iter().chain(typed(&frame.to_string())));
        load_cursor(&mut app);
        let slot = &app.images[&frame][0];
        let screen = snapshot(&app, 100, 30).to_string();
        if expect.is_empty() {
            assert!(matches!(slot, ImageSlot::Loaded(_)), "{slot:?}");
            assert!(
                !screen.contains("not a readable JPEG") && !screen.contains("is missing"),
                "{screen}"
            );
        } else {
            assert!(screen.contains(expect), "frame {frame}: {screen}");
        }
    }
}

fn digest(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap()
}

fn run_script(dir: &Path, script: Vec<Event>) -> ReviewApp {
    let session = Session::open(dir).unwrap();
    let mut terminal = Terminal::new(TestBackend::new(80, 24)).unwrap();
    let send = Box::new(move |events: EventSender| {
        for e in script {
            events.send(e);
        }
        events.send(ch('q'));
    });
    review(&mut terminal, session, Keymap::default_keymap(), None, Inputs::Scripted(send), 0, None)
        .unwrap()
}

#[test]
fn the_loop_journals_edits_undo_and_redo_across_restarts_and_never_touches_the_recording() {
    let (dir, _) = session(120);
    let s = dir.path().join("s");
    let originals = ["driving_log.csv", "frames.csv"].map(|f| digest(&s.join(f)));
    let mut script = vec![key(KeyCode::Up), ch('i'), key(KeyCode::Up), ch('o'), ch('x')];
    script.extend([key(KeyCode::Up), ch('i'), key(KeyCode::Right), ch('o'), ch('s')]);
    script.extend(typed("0.9"));
    script.extend([ch('u')]);
    let app = run_script(&s, script);
    assert_eq!(app.view.revision, 3, "delete, set, undo: {:?}", app.log);
    assert_eq!(app.undo.as_deref(), Some("delete 10..21"));
    assert_eq!(app.redo.as_deref(), Some("set 0.9 on 30..32"));

    let reopened = Session::open(&s).unwrap().effective();
    assert!(reopened.frames[10..21].iter().all(|f| f.deleted));
    assert!(!reopened.frames[21].deleted);
    assert!(reopened.frames[30..32].iter().all(|f| f.steering != 0.9), "the set was undone");

    // After a restart, redo brings the set back.
    let redo = Event::Input(Input::Key(KeyEvent::new(KeyCode::Char('r'), KeyModifiers::CONTROL)));
    let app = run_script(&s, vec![redo]);
    assert_eq!(app.undo.as_deref(), Some("set 0.9 on 30..32"));
    let view = Session::open(&s).unwrap().effective();
    assert!(view.frames[30..32].iter().all(|f| f.steering == 0.9));
    assert_eq!(
        ["driving_log.csv", "frames.csv"].map(|f| digest(&s.join(f))),
        originals,
        "the recording is untouched"
    );

    let out = dir.path().join("out");
    let report = pitwall::recording::export::export(&Session::open(&s).unwrap(), &out).unwrap();
    assert_eq!(report.frames, 120 - 11);
}

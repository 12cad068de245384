//! Review's track map: the car at the cursor's frame, the session's collision and edge
//! excursion where they happened, and the selection as a highlighted stretch (a snapshot of a
//! session whose frames are placed along the speedway); a session without positions says why
//! there is no map.

mod common;

use std::sync::Arc;

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use pitwall::input::Keymap;
use pitwall::recording::reader::Session;
use pitwall::tui::event::{Event, Input};
use pitwall::tui::review::ReviewApp;
use pitwall::tui::review::app::Overlay;
use pitwall::tui::review::render::{ReviewPanes, render};
use ratatui::Terminal;
use ratatui::backend::TestBackend;

fn ch(c: char) -> Event {
    Event::Input(Input::Key(KeyEvent::new(KeyCode::Char(c), KeyModifiers::NONE)))
}

/// 120 frames 20 m apart from the line: a collision at frame 30 (600 m), off an edge over
/// frames 60-64 (1,200 m).
fn placed_session(dir: &std::path::Path) -> Arc<Session> {
    let (recorder, _events) = common::recorder(dir);
    for i in 0..120 {
        let mut frame = common::frame(i);
        frame.s_m = Some(i as f64 * 20.0);
        frame.collision = Some(i == 30);
        frame.off_edge = Some((60..65).contains(&i));
        recorder.submit(frame).unwrap();
    }
    recorder.finish().unwrap();
    Arc::new(Session::open(dir).unwrap())
}

fn text_of(backend: &TestBackend) -> String {
    let buffer = backend.buffer();
    (0..buffer.area.height)
        .map(|y| (0..buffer.area.width).map(|x| buffer[(x, y)].symbol()).collect::<String>() + "\n")
        .collect()
}

#[test]
fn the_map_follows_the_cursor_and_draws_the_selection() {
    let dir = tempfile::tempdir().unwrap();
    let session = placed_session(&dir.path().join("s"));
    let rows = std::fs::read_to_string(dir.path().join("s/frames.csv")).unwrap();
    assert!(rows.lines().next().unwrap().ends_with(",s_m"), "the sidecar places each frame");
    let mut app = ReviewApp::new(Keymap::default_keymap(), session, None, None);
    assert!(app.track_map.is_some());
    // Frames 90 to 100 (1,800 to 2,000 m) selected, the cursor on frame 100.
    app.cursor = 90;
    app.update(0.0, ch('i'));
    app.cursor = 100;
    app.update(0.1, ch('o'));
    app.update(0.2, ch('M'));
    assert_eq!(app.overlay, Overlay::Map);
    let mut terminal = Terminal::new(TestBackend::new(80, 24)).unwrap();
    let mut panes = ReviewPanes::default();
    terminal.draw(|f| render(&app, &mut panes, f.area(), f.buffer_mut())).unwrap();
    let text = text_of(terminal.backend());
    assert!(text.contains("frame 100 ●") && text.contains('●'), "{text}");
    // Two in the title's legend, and one collision and one excursion on the track.
    assert_eq!(text.matches('✖').count(), 4, "{text}");
    insta::assert_snapshot!("review_map_80x24", text);
    app.update(0.3, ch('M'));
    assert_eq!(app.overlay, Overlay::None);
}

#[test]
fn a_session_without_positions_has_no_map_and_says_why() {
    let dir = tempfile::tempdir().unwrap();
    common::write_session(&dir.path().join("s"), 20);
    let session = Arc::new(Session::open(dir.path().join("s")).unwrap());
    let mut app = ReviewApp::new(Keymap::default_keymap(), session, None, None);
    app.update(0.0, ch('M'));
    assert_eq!(app.overlay, Overlay::None);
    assert!(app.log.iter().any(|(_, m)| m.starts_with("no track map")), "{:?}", app.log);
}

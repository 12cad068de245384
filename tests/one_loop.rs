//! The drive loop opens review as a screen of its own loop: the threads running after review
//! are the ones that ran before it, and no tick waits in the channel while review shows.
//!
//! This binary holds one test, so the process's threads are this test's alone.

mod common;

use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use pitwall::tui::event::{Event, EventSender, Input};
use pitwall::tui::screen::Screen;
use ratatui::Terminal;
use ratatui::backend::TestBackend;

/// When the threads were listed, and their names.
type Snapshot = (&'static str, Vec<String>);

#[test]
fn review_opens_in_the_drive_loop_and_leaves_its_threads_and_ticks_as_they_were() {
    let workspace = tempfile::tempdir().unwrap();
    common::write_session(&workspace.path().join("20261221T100000Z_speedway"), 60);
    let seen: Arc<Mutex<Vec<Snapshot>>> = Arc::default();
    let record = seen.clone();
    let script = Box::new(move |events: EventSender| {
        let key = |c| Event::Input(Input::Key(KeyEvent::new(c, KeyModifiers::NONE)));
        let pause = |s| std::thread::sleep(Duration::from_secs_f64(s));
        pause(1.0);
        record.lock().unwrap().push(("before", common::thread_names("self")));
        events.send(key(KeyCode::Tab));
        pause(0.5);
        events.send(key(KeyCode::Enter));
        pause(2.0);
        record.lock().unwrap().push(("during", common::thread_names("self")));
        events.send(key(KeyCode::Char('q')));
        pause(1.0);
        record.lock().unwrap().push(("after", common::thread_names("self")));
        events.send(key(KeyCode::Char('q')));
    });
    let mut terminal = Terminal::new(TestBackend::new(100, 30)).unwrap();
    let (app, trace) = common::drive_scripted(&mut terminal, workspace.path(), script);
    assert!(matches!(app.screen, Screen::Drive), "quit from the drive screen");
    let log: Vec<&str> = app.log.iter().map(|(_, line)| &**line).collect();
    let back = PathBuf::from("20261221T100000Z_speedway");
    assert!(
        log.iter()
            .any(|l| l.starts_with("back from review of") && l.contains(&*back.to_string_lossy())),
        "review opened and returned: {log:?}"
    );

    let seen = seen.lock().unwrap();
    let [(_, before), (_, during), (_, after)] = &seen[..] else { panic!("{seen:?}") };
    assert!(during.iter().any(|t| t == "frame-loader"), "review's loader ran: {during:?}");
    assert_eq!(before, after, "the same threads before and after review");
    for name in ["tick", "workspace", "scripted-input"] {
        assert_eq!(before.iter().filter(|t| *t == name).count(), 1, "one {name}: {before:?}");
    }
    assert_eq!(
        during.iter().filter(|t| *t == "tick").count(),
        1,
        "review runs on the drive's tick: {during:?}"
    );

    let reviewing = trace.ticks.iter().filter(|t| t.screen == "review").count();
    assert!(reviewing > 50, "the one loop handled review's ticks: {reviewing}");
    let worst = trace.ticks.iter().map(|t| t.lag_s).fold(0.0, f64::max);
    // Review showed for two seconds: a tick queued behind it would have waited that long.
    assert!(worst < 1.0, "no tick waited in the channel: the worst waited {worst:.3} s");
}

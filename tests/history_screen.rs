//! The laps/history screen: `H` on the drive screen pauses the sim and asks the loop for the
//! history; the iterations table and the two plots are drawn from the loop's answer (snapshot);
//! `esc` closes it and restores the pause state. The rows come from a real history log written
//! by the same functions `pitwall train` and `pitwall eval` use.

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use pitwall::eval::history::{self, Entry, iterations};
use pitwall::eval::{EvalReport, Verdict};
use pitwall::input::Keymap;
use pitwall::link::LinkCommand;
use pitwall::model::file::{SessionRef, TrainingInfo};
use pitwall::sim::race::LapRecord;
use pitwall::train::TrainReport;
use pitwall::tui::event::{Event, Input, WorkspaceEvent};
use pitwall::tui::screen::Screen;
use pitwall::tui::screens::history::render;
use pitwall::tui::{App, Command};
use ratatui::Terminal;
use ratatui::backend::TestBackend;

fn key(code: KeyCode) -> Event {
    Event::Input(Input::Key(KeyEvent::new(code, KeyModifiers::NONE)))
}

fn trained(model: &str, sessions: &[(&str, usize)], laps: u32) -> Entry {
    Entry::Train {
        at: "2026-12-13T20:00:00.000Z".into(),
        model: model.into(),
        laps: Some(laps),
        training: TrainingInfo {
            sessions: sessions
                .iter()
                .map(|(p, f)| SessionRef { path: (*p).into(), revision: 0, frames: *f })
                .collect(),
            seed: 1,
            batch_size: 100,
            learning_rate: 1e-3,
            settings: std::collections::BTreeMap::default(),
        },
        report: TrainReport {
            stages: Vec::new(),
            train_samples: 0,
            val_samples: 0,
            sessions: Vec::new(),
            cancelled: false,
        },
    }
}

fn evaluated(model: &str, mph: f64, pass: bool, alt_s: f64) -> EvalReport {
    let lap = LapRecord {
        time_s: alt_s,
        edge_excursions: 0,
        edge_time_s: 0.0,
        collisions: 0,
        max_speed_mph: mph,
    };
    let laps = if pass { vec![lap; 5] } else { Vec::new() };
    EvalReport {
        model: model.into(),
        track: "lake".into(),
        world: None,
        laps_requested: 5,
        set_speed_mph: Some(mph),
        speed_cap_mph: mph,
        verdict: Verdict {
            pass,
            edge_check: true,
            reason: if pass { "all 5 laps".into() } else { "collision in lap 1".into() },
        },
        alt_s: pass.then_some(alt_s),
        edge_excursions: 0,
        edge_excursions_per_lap: 0.0,
        edge_time_s: 0.0,
        mean_abs_offset_m: 0.3,
        max_speed_mph: mph,
        sim_s: 500.0,
        wall_s: 20.0,
        interventions: None,
        incidents: Vec::new(),
        laps,
    }
}

#[test]
fn the_history_screen_opens_draws_the_iterations_and_closes() {
    let dir = tempfile::tempdir().unwrap();
    let ws = dir.path();
    let m = |n: u32| format!("ws/models/m{n}.safetensors");
    history::append(ws, &trained(&m(1), &[("ws/e1", 984)], 1)).unwrap();
    history::record_eval(ws, &evaluated(&m(1), 40.0, false, 0.0)).unwrap();
    history::append(ws, &trained(&m(2), &[("ws/e1", 984), ("ws/d1", 989)], 2)).unwrap();
    history::record_eval(ws, &evaluated(&m(2), 40.0, true, 98.0)).unwrap();
    history::record_eval(ws, &evaluated(&m(2), 50.0, true, 79.4)).unwrap();
    history::append(ws, &trained(&m(3), &[("ws/e1", 984), ("ws/d1", 989), ("ws/d2", 990)], 3))
        .unwrap();
    history::record_eval(ws, &evaluated(&m(3), 60.0, true, 66.1)).unwrap();
    let (entries, warnings) = history::read(ws);
    assert!(warnings.is_empty());
    let rows = iterations(&entries);

    let mut app = App::new(Keymap::default_keymap(), 30.0, 25.0);
    let out = app.update(1.0, key(KeyCode::Char('H')));
    assert!(matches!(
        out.as_slice(),
        [Command::Link(LinkCommand::Pause(true)), Command::LoadHistory]
    ));
    app.update(1.1, Event::Workspace(WorkspaceEvent::History { rows, warnings: Vec::new() }));
    // Drive keys do nothing while the history is shown.
    assert!(app.update(1.2, key(KeyCode::Char('r'))).is_empty());

    let mut terminal = Terminal::new(TestBackend::new(100, 30)).unwrap();
    terminal.draw(|f| render(&app, f.area(), f.buffer_mut())).unwrap();
    let text = format!("{}", terminal.backend());
    assert!(text.contains("history: 3 models"), "{text}");
    assert!(text.contains("m2.safetensors") && text.contains("79.40"), "{text}");
    insta::assert_snapshot!("history_100x30", terminal.backend());
    let mut narrow = Terminal::new(TestBackend::new(80, 24)).unwrap();
    narrow.draw(|f| render(&app, f.area(), f.buffer_mut())).unwrap();
    insta::assert_snapshot!("history_80x24", narrow.backend());

    let out = app.update(2.0, key(KeyCode::Esc));
    assert!(matches!(app.screen, Screen::Drive));
    assert!(matches!(out.as_slice(), [Command::Link(LinkCommand::Pause(false))]));
}

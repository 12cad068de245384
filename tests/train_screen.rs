//! The train screen: `App::update` fed the keys and the worker's reports (choose sessions, stage
//! and epochs, start, follow the curves, cancel, load the result into the drive screen), a
//! whole-screen snapshot, and the real "train" worker on a small real session.

mod common;

use std::path::PathBuf;
use std::sync::mpsc::channel;
use std::time::{Duration, Instant};

use crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use pitwall::eval::{EvalReport, Verdict};
use pitwall::input::Keymap;
use pitwall::link::{LinkCommand, LinkEvent};
use pitwall::model::{HeadKind, Model, TrainedHeads};
use pitwall::train::{EpochReport, Stage, TrainEvent, TrainReport};
use pitwall::tui::event::{Event, EventSender, Input, WorkspaceEvent};
use pitwall::tui::screen::Screen;
use pitwall::tui::screens::train;
use pitwall::tui::training::state::Phase;
use pitwall::tui::training::{TrainRequest, TrainUpdate, TrainWorker};
use pitwall::tui::{App, Command};
use pitwall::workspace::SessionSummary;
use ratatui::Terminal;
use ratatui::backend::TestBackend;

fn key(code: KeyCode) -> Event {
    Event::Input(Input::Key(KeyEvent::new(code, KeyModifiers::NONE)))
}

fn ch(c: char) -> Event {
    key(KeyCode::Char(c))
}

fn session(name: &str, frames: usize, revision: usize) -> SessionSummary {
    SessionSummary {
        path: PathBuf::from("recordings").join(name),
        name: name.into(),
        frames,
        revision,
    }
}

fn previous_eval() -> EvalReport {
    let lap = |time_s: f64, edges: u32| pitwall::sim::race::LapRecord {
        time_s,
        edge_excursions: edges,
        edge_time_s: 0.2 * f64::from(edges),
        collisions: 0,
        max_speed_mph: 30.1,
    };
    EvalReport {
        model: "recordings/models/lap3.safetensors".into(),
        track: "speedway".into(),
        world: None,
        laps_requested: 5,
        set_speed_mph: Some(30.0),
        speed_cap_mph: 30.0,
        laps: vec![lap(101.2, 0), lap(100.9, 1), lap(101.0, 0), lap(101.4, 0), lap(100.8, 2)],
        verdict: Verdict { pass: true, edge_check: false, reason: "all 5 laps".into() },
        alt_s: Some(101.06),
        edge_excursions: 3,
        edge_excursions_per_lap: 0.6,
        edge_time_s: 0.6,
        mean_abs_offset_m: 0.4,
        max_speed_mph: 30.1,
        sim_s: 505.3,
        wall_s: 9.0,
        interventions: None,
        incidents: Vec::new(),
    }
}

fn epoch(head: HeadKind, epoch: u32, train: f64, val: f64, best: bool) -> Event {
    Event::Training(TrainUpdate::Progress(TrainEvent::Epoch(EpochReport {
        head,
        epoch,
        train_loss: train,
        val_loss: Some(val),
        samples_per_s: 31.5,
        best,
    })))
}

fn batch(head: HeadKind, epoch: u32, batch: usize, loss: f64) -> Event {
    Event::Training(TrainUpdate::Progress(TrainEvent::Batch {
        head,
        epoch,
        batch,
        batches: 4,
        loss,
    }))
}

fn screen(app: &App, width: u16, height: u16) -> TestBackend {
    let mut terminal = Terminal::new(TestBackend::new(width, height)).unwrap();
    terminal.draw(|f| train::render(app, f.area(), f.buffer_mut())).unwrap();
    terminal.backend().clone()
}

/// The worker's reports of a run two epochs (and one batch) into stage 1, at 4.5..13.6 s.
fn feed_two_epochs(app: &mut App) {
    let loaded = TrainUpdate::Loaded { train: 4000, val: 420, skipped: 0, seconds: 2.5 };
    app.update(4.5, Event::Training(loaded));
    app.update(
        4.6,
        Event::Training(TrainUpdate::Progress(TrainEvent::StageStarted {
            head: HeadKind::Steering,
            baseline_val_loss: Some(0.012),
        })),
    );
    let losses = [0.04, 0.02, 0.011, 0.008];
    for (b, loss) in losses.iter().enumerate() {
        app.update(5.0 + b as f64, batch(HeadKind::Steering, 1, b + 1, *loss));
    }
    app.update(9.0, epoch(HeadKind::Steering, 1, 0.02, 0.006, true));
    for (b, loss) in losses.iter().enumerate() {
        app.update(9.5 + b as f64, batch(HeadKind::Steering, 2, b + 1, loss / 4.0));
    }
    app.update(13.5, epoch(HeadKind::Steering, 2, 0.005, 0.003, true));
    app.update(13.6, batch(HeadKind::Steering, 3, 1, 0.004));
}

#[test]
fn the_train_screen_starts_a_run_follows_it_and_loads_the_result_into_the_drive_screen() {
    let mut app = App::new(Keymap::default_keymap(), 30.0, 25.0);
    let out = app.update(1.0, ch('t'));
    assert!(matches!(app.screen, Screen::Train));
    assert!(
        matches!(
            out.as_slice(),
            [Command::Link(LinkCommand::Pause(true)), Command::OpenTrain { model: None }]
        ),
        "{out:?}"
    );
    assert!(
        app.update(1.1, key(KeyCode::Left)).is_empty(),
        "the screen holds the keys: no steering"
    );
    app.update(
        1.2,
        Event::Workspace(WorkspaceEvent::TrainSetup {
            sessions: vec![session("c", 900, 2), session("b", 1200, 0), session("a", 300, 5)],
            previous_eval: Some(Box::new(previous_eval())),
        }),
    );
    assert_eq!(app.train.chosen, [true, false, false], "the newest is chosen");
    app.update(1.3, key(KeyCode::Down));
    app.update(1.4, ch(' '));
    app.update(1.5, ch('s'));
    app.update(1.6, ch('+'));
    assert_eq!(app.train.stage, Stage::Both);
    assert_eq!(app.train.epochs, 20);
    // Throttle alone needs the loaded model's backbone.
    app.update(1.7, ch('s'));
    assert!(app.update(1.8, key(KeyCode::Enter)).is_empty());
    assert!(app.log.back().unwrap().1.contains("load one first"));
    app.update(1.9, ch('s'));
    app.update(1.95, ch('s'));
    assert_eq!(app.train.stage, Stage::Both);

    let out = app.update(2.0, key(KeyCode::Enter));
    let [Command::StartTraining(request)] = out.as_slice() else { panic!("{out:?}") };
    assert_eq!(
        **request,
        TrainRequest {
            sessions: vec![PathBuf::from("recordings/c"), PathBuf::from("recordings/b")],
            stage: Stage::Both,
            epochs: 20,
            init: None,
        }
    );
    assert!(app.update(2.1, key(KeyCode::Enter)).is_empty(), "one run at a time");

    feed_two_epochs(&mut app);
    let run = app.train.run.as_ref().unwrap();
    assert_eq!(run.phase, Phase::Training);
    let curves = &run.curves[0];
    assert_eq!(curves.train, [(1.0, 0.02), (2.0, 0.005)]);
    assert_eq!(curves.val, [(1.0, 0.006), (2.0, 0.003)]);
    assert_eq!(curves.batches.len(), 1, "batch points are the epoch in progress");
    assert_eq!(curves.best, Some((2, 0.003)));
    assert_eq!(curves.baseline, Some(0.012));
    // 2.25 of 40 epochs (20 per stage, two stages) in 9.1 s since loading.
    assert!((run.fraction_done() - 2.25 / 40.0).abs() < 1e-9);
    let eta = run.eta_s(13.6).unwrap();
    assert!((eta - 9.1 * (40.0 - 2.25) / 2.25).abs() < 1e-6, "{eta}");
    insta::assert_snapshot!("train_100x30", screen(&app, 100, 30));
    insta::assert_snapshot!("train_80x24", screen(&app, 80, 24));

    // Leaving the screen: the sim resumes, the run goes on.
    let out = app.update(14.0, key(KeyCode::Esc));
    assert!(matches!(app.screen, Screen::Drive));
    assert!(matches!(out.as_slice(), [Command::Link(LinkCommand::Pause(false))]), "{out:?}");
    assert!(app.update(14.1, ch('L')).is_empty(), "nothing to load yet");
    let path = PathBuf::from("recordings/models/model-x.safetensors");
    let report = TrainReport {
        stages: Vec::new(),
        train_samples: 4000,
        val_samples: 420,
        sessions: Vec::new(),
        cancelled: false,
    };
    app.update(
        20.0,
        Event::Training(TrainUpdate::Finished { path: path.clone(), report: Box::new(report) }),
    );
    assert!(app.log.back().unwrap().1.contains("L loads it"), "{:?}", app.log.back());
    let out = app.update(20.1, ch('L'));
    assert!(matches!(out.as_slice(), [Command::Link(LinkCommand::LoadModel(p))] if *p == path));

    // With a model loaded, throttle trains on its backbone; cancel stops the run.
    app.update(
        21.0,
        Event::Link(LinkEvent::ModelLoaded { path: path.clone(), heads: TrainedHeads::STEERING }),
    );
    app.update(21.1, ch('t'));
    app.update(21.2, ch('s'));
    assert_eq!(app.train.stage, Stage::Throttle, "the screen kept its choices");
    let out = app.update(21.4, key(KeyCode::Enter));
    let [Command::StartTraining(request)] = out.as_slice() else { panic!("{out:?}") };
    assert_eq!(request.init.as_deref(), Some(path.as_path()));
    assert!(matches!(app.update(21.5, ch('c')).as_slice(), [Command::CancelTraining]));
    assert_eq!(app.train.run.as_ref().unwrap().phase, Phase::Cancelling);
}

#[test]
fn the_worker_trains_real_sessions_reports_each_step_and_keeps_the_checkpoint_on_cancel() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("s1");
    common::write_session(&data, 30);
    let (tx, rx) = channel();
    let events = EventSender::new(tx, Instant::now());
    let request = TrainRequest {
        sessions: vec![data.clone()],
        stage: Stage::Steering,
        epochs: 2,
        init: None,
    };
    let out = dir.path().join("models").join("m.safetensors");
    let _worker =
        TrainWorker::spawn(request.clone(), out.clone(), Some(dir.path().into()), events.clone())
            .unwrap();
    let mut seen = Vec::new();
    let finished = loop {
        let e = rx.recv_timeout(Duration::from_mins(10)).expect("the worker reports");
        match e.event {
            Event::Training(TrainUpdate::Finished { path, report }) => break (path, report),
            Event::Training(TrainUpdate::Failed(m)) => panic!("{m}"),
            Event::Training(u) => seen.push(u),
            other => panic!("{other:?}"),
        }
    };
    assert!(matches!(seen[0], TrainUpdate::Loaded { train, .. } if train > 0), "{:?}", seen[0]);
    let epochs =
        seen.iter().filter(|u| matches!(u, TrainUpdate::Progress(TrainEvent::Epoch(_)))).count();
    assert_eq!(epochs, 2);
    assert_eq!(finished.0, out);
    assert!(!finished.1.cancelled);
    let model = Model::load(&out).unwrap();
    assert!(model.meta.heads.steering.trained);
    let checkpoint = pitwall::train::checkpoint::default_path(&out);
    assert!(!checkpoint.exists(), "a finished run leaves no checkpoint");
    let (history, _) = pitwall::eval::history::read(dir.path());
    let [pitwall::eval::history::Entry::Train { model, training, report, .. }] = &history[..]
    else {
        panic!("one training entry in the history: {history:?}");
    };
    assert_eq!(model, &out.display().to_string());
    assert_eq!(training.sessions.len(), 1);
    assert_eq!(report.stages[0].epochs.len(), 2);

    // Cancelled after the first epoch: the model so far is written, the checkpoint stays.
    let long = TrainRequest { epochs: 50, ..request };
    let worker = TrainWorker::spawn(long, out.clone(), None, events).unwrap();
    let report = loop {
        let e = rx.recv_timeout(Duration::from_mins(10)).expect("the worker reports");
        match e.event {
            Event::Training(TrainUpdate::Progress(TrainEvent::Epoch(_))) => worker.cancel(),
            Event::Training(TrainUpdate::Finished { report, .. }) => break report,
            Event::Training(TrainUpdate::Failed(m)) => panic!("{m}"),
            _ => {}
        }
    };
    assert!(report.cancelled);
    // The worker trains on while the cancel travels from this thread: an epoch or a few more.
    let epochs = report.stages[0].epochs.len();
    assert!((1..50).contains(&epochs), "{epochs} of 50 epochs");
    assert!(checkpoint.exists(), "kept for --resume");
    worker.stop();
}

//! Practice from a failure, below the screens: a snapshot restores the car exactly on every
//! built-in track (the same controls then drive the same path), every incident carries the
//! state 5 s before it, a practice try from there meets the same failure and goes back to
//! the start, and `pitwall record --practice-failures` records tagged frames over the stretches
//! of a real failing evaluation.

use std::process::Command;
use std::sync::Arc;

use pitwall::recording::Session;
use pitwall::sim::car::MPS_PER_MPH;
use pitwall::sim::expert::{Expert, ExpertConfig, SpeedMode};
use pitwall::sim::practice::{Failure, Practice, Stretch, TryOutcome};
use pitwall::sim::race::IncidentKind;
use pitwall::sim::simulator::{SimConfig, Simulator};
use pitwall::sim::track::Track;
use pitwall::sim::{Controls, Truth};

fn close(a: &Truth, b: &Truth) -> bool {
    (a.x - b.x).hypot(a.y - b.y) < 0.01
}

/// The scripted expert drives `seconds` on `track` at `mph`; returns the simulator and every
/// physics step's command.
fn expert_drive(track: &Arc<Track>, mph: f64, seconds: f64) -> (Simulator, Vec<Controls>) {
    let config = SimConfig { speed_cap_mph: mph, ..SimConfig::default() };
    let mut sim = Simulator::new(track.clone(), config);
    let speed = SpeedMode::Cruise { set_mps: mph * MPS_PER_MPH };
    let mut expert =
        Expert::new(track, ExpertConfig { speed, ..ExpertConfig::default() }, config.car, 100.0);
    let mut controls = Vec::new();
    while sim.time() < seconds {
        let c = expert.control(&sim);
        controls.push(c);
        sim.step(c);
    }
    (sim, controls)
}

#[test]
fn a_snapshot_restores_the_car_exactly_and_the_same_controls_drive_the_same_path() {
    for name in Track::builtin_names() {
        let track = Track::builtin(name).unwrap();
        let (original, controls) = expert_drive(&track, 50.0, 40.0);
        // Replay the run, keeping every frame's snapshot and the path after it; restore the
        // one taken deepest in a turn (the wheel angle matters most there).
        let mut sim = Simulator::new(track.clone(), *original.config());
        let mut path = Vec::new();
        let mut kept = Vec::new();
        for (step, c) in controls.iter().enumerate() {
            if sim.frame_due() && sim.time() > 5.0 && sim.time() < 30.0 {
                kept.push((step, sim.snapshot()));
            }
            sim.step(*c);
            path.push(sim.truth());
        }
        let (step, snapshot) = *kept
            .iter()
            .max_by(|a, b| a.1.steer_rad.abs().total_cmp(&b.1.steer_rad.abs()))
            .unwrap();
        assert!(snapshot.steer_rad.abs() > 0.01, "{name}: no turn to restore in");
        let mut restored = Simulator::new(track.clone(), *original.config());
        restored.restore(&snapshot);
        let at = restored.truth();
        let then = if step == 0 { at } else { path[step - 1] };
        assert!(close(&at, &then), "{name}: restored at {at:?}, not {then:?}");
        let speed = (snapshot.speed_mps - restored.car().state.speed) / MPS_PER_MPH;
        assert!(speed.abs() < 0.1, "{name}: speed off by {speed} mph");
        // The same commands from the restored state retrace the run to the micrometre for 5 s:
        // pose, speed and wheel angle all came back.
        for (k, c) in controls[step..step + 500].iter().enumerate() {
            restored.step(*c);
            let (a, b) = (restored.truth(), path[step + k]);
            let off = (a.x - b.x).hypot(a.y - b.y);
            assert!(off < 1e-6, "{name}: {off} m off the run {k} steps after the restore");
        }
    }
}

#[test]
fn an_incident_carries_the_state_5_s_before_and_practice_from_it_meets_the_same_failure() {
    let track = Track::builtin("speedway").unwrap();
    let config = SimConfig { speed_cap_mph: 70.0, ..SimConfig::default() };
    // Full throttle, wheel straight: the first turn ends it in the wall.
    let ahead = Controls { throttle: 1.0, ..Controls::default() };
    let mut sim = Simulator::new(track.clone(), config);
    let mut trail = Vec::new();
    let incident = loop {
        if sim.frame_due() {
            trail.push(sim.snapshot());
        }
        let events = sim.step(ahead);
        if events.collision.is_some() {
            break sim.incidents(&events).find(|i| i.kind == IncidentKind::Collision).unwrap();
        }
        assert!(sim.time() < 120.0, "no collision");
    };
    let before = incident.before.expect("a collision keeps the state before it");
    let lead = incident.t_s - before.t_s;
    // The frame at or just before 5 s earlier: frames are 0.1 s apart.
    assert!((5.0 - 1e-9..5.1).contains(&lead), "{lead} s before");
    let recorded = trail.iter().find(|s| (s.t_s - before.t_s).abs() < 1e-9).unwrap();
    assert_eq!(recorded, &before, "the state is the one the run had then");

    let stretch = Stretch::before(Failure { id: 1, incident }, track.length(), 50.0).unwrap();
    let mut practice = Practice::begin(&mut sim, stretch);
    assert!((sim.car().state.speed - before.speed_mps).abs() < 0.1 * MPS_PER_MPH);
    let mut tries = Vec::new();
    while tries.len() < 2 {
        let events = sim.step(ahead);
        if let Some(end) = practice.follow(&sim, &events) {
            // Deterministic physics: the same controls from the same state hit the same wall.
            assert!((sim.track_point().s - incident.s_m).abs() < 1.0, "{} m", sim.track_point().s);
            tries.push(end);
            practice.again(&mut sim);
            assert!((sim.track_point().s - before.s_m).abs() < 0.01, "back at the start");
            assert!(sim.truth().collision, "the next frame still says the try ended in a wall");
        }
    }
    assert!(tries.iter().all(|t| t.outcome == TryOutcome::Collided && t.failure == 1));
    assert_eq!((tries[0].attempt, tries[1].attempt), (1, 2));
}

#[test]
fn the_stretch_runs_from_the_state_before_to_50_m_past_the_failure() {
    let track = Track::builtin("technical").unwrap();
    let (sim, _) = expert_drive(&track, 40.0, 30.0);
    let before = sim.snapshot();
    let incident = pitwall::sim::race::Incident {
        kind: IncidentKind::EdgeExcursion,
        lap: 1,
        s_m: (before.s_m + 120.0) % track.length(),
        segment: track.segment_at(before.s_m + 120.0),
        t_s: before.t_s + 5.0,
        before: Some(before),
    };
    let stretch = Stretch::before(Failure { id: 7, incident }, track.length(), 50.0).unwrap();
    assert!((stretch.length_m - 170.0).abs() < 1e-6, "{}", stretch.length_m);
    let mut sim = Simulator::new(track.clone(), *sim.config());
    let mut practice = Practice::begin(&mut sim, stretch);
    // The expert drives it clean: the try ends 50 m past the failure.
    let speed = SpeedMode::Cruise { set_mps: 40.0 * MPS_PER_MPH };
    let config = ExpertConfig { speed, ..ExpertConfig::default() };
    let mut expert = Expert::new(&track, config, sim.config().car, 100.0);
    let end = loop {
        let events = sim.step(expert.control(&sim));
        if let Some(end) = practice.follow(&sim, &events) {
            break end;
        }
        assert!(sim.time() < 100.0, "the try never ended");
    };
    assert_eq!(end.outcome, TryOutcome::Cleared);
    let past = track.line.delta_s(incident.s_m, sim.track_point().s);
    assert!((past - 50.0).abs() < 1.0, "ended {past} m past the failure");
    practice.again(&mut sim);
    assert_eq!(practice.attempt(), 2);
    // A stopped car is given up on and put back.
    let end = loop {
        let events = sim.step(Controls { brake: 1.0, ..Controls::default() });
        if let Some(end) = practice.follow(&sim, &events) {
            break end;
        }
    };
    assert_eq!(end.outcome, TryOutcome::Stalled);
    assert!(
        Stretch::before(
            Failure { id: 1, incident: pitwall::sim::race::Incident { before: None, ..incident } },
            1.0,
            1.0
        )
        .is_none()
    );
}

fn pitwall(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_pitwall")).args(args).output().unwrap()
}

#[test]
fn record_practice_failures_rides_along_over_the_stretches_of_a_failing_evaluation() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("seeded.safetensors");
    let m = model.to_str().unwrap();
    assert!(pitwall(&["model", "init", "--seed", "1", "--out", m]).status.success());
    // An untrained network drives into the first wall it meets.
    let ws = dir.path().join("ws");
    let eval = pitwall(&[
        "eval",
        "--model",
        m,
        "--set-speed",
        "30",
        "--laps",
        "1",
        "--workspace",
        ws.to_str().unwrap(),
        "--json",
    ]);
    assert!(!eval.status.success(), "it fails the protocol");
    let eval_json = dir.path().join("eval.json");
    std::fs::write(&eval_json, &eval.stdout).unwrap();
    let report: serde_json::Value = serde_json::from_slice(&eval.stdout).unwrap();
    let incidents = report["incidents"].as_array().unwrap();
    assert!(
        incidents.iter().any(|i| i["kind"] == "collision" && i["before"].is_object()),
        "{report}"
    );
    // The history keeps them, for the drive screen's map and practice.
    let (entries, _) = pitwall::eval::history::read(&ws);
    let past = pitwall::eval::history::past_incidents(&entries, "speedway", 50);
    assert_eq!(serde_json::to_value(&past).unwrap(), report["incidents"]);
    assert!(pitwall::eval::history::past_incidents(&entries, "technical", 50).is_empty());
    assert_eq!(
        pitwall::eval::history::past_incidents(&entries, "speedway", 1),
        past[past.len() - 1..]
    );

    let out = dir.path().join("practice");
    let run = pitwall(&[
        "record",
        "--model",
        m,
        "--speed",
        "30",
        "--practice-failures",
        eval_json.to_str().unwrap(),
        "--practice-frames",
        "120",
        "--cameras",
        "center",
        "--out",
        out.to_str().unwrap(),
        "--no-history",
        "--json",
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let doc: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let tries = doc["practice"]["tries"].as_array().unwrap();
    assert!(!tries.is_empty(), "{doc}");
    assert_eq!(doc["practice"]["frames"], 120);
    let session = Session::open(&out).unwrap();
    assert_eq!(session.frames.len(), 120);
    let view = session.effective();
    let practised =
        |id: u64| incidents.get(id as usize - 1).is_some_and(|i| i["before"].is_object());
    for frame in &view.frames {
        let practice: Vec<&String> =
            frame.tags.iter().filter(|t| t.starts_with("practice-")).collect();
        assert_eq!(practice.len(), 1, "frame {} tags {:?}", frame.index, frame.tags);
        let id: u64 = practice[0]["practice-".len()..].parse().unwrap();
        assert!(id >= 1 && practised(id), "{id}: {report}");
    }
    // Every frame was labelled by the riding expert.
    let sidecar = std::fs::read_to_string(out.join("frames.csv")).unwrap();
    assert!(
        sidecar.lines().skip(1).all(|l| l.contains("dagger") || l.contains("intervention")),
        "{sidecar}"
    );

    // A report of another track is refused, naming the file.
    let wrong = pitwall(&[
        "record",
        "--model",
        m,
        "--speed",
        "30",
        "--track",
        "technical",
        "--practice-failures",
        eval_json.to_str().unwrap(),
        "--out",
        dir.path().join("x").to_str().unwrap(),
        "--no-history",
    ]);
    assert!(!wrong.status.success());
    let stderr = String::from_utf8_lossy(&wrong.stderr);
    assert!(stderr.contains("eval.json") && stderr.contains("speedway"), "{stderr}");
}

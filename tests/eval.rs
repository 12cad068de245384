//! The evaluation protocol's logic on scripted runs, the sweep's answer, and the workspace
//! history's round trip (including a torn last line).

use pitwall::eval::history::{self, Entry, iterations, record_eval};
use pitwall::eval::{EvalConfig, EvalReport, judge, max_stable_speed, sweep};
use pitwall::model::file::{Model, ModelMeta};
use pitwall::model::pilotnet::PilotNet;
use pitwall::sim::race::LapRecord;
use pitwall::sim::track::Track;

fn lap(time_s: f64, edges: u32, collisions: u32) -> LapRecord {
    LapRecord {
        time_s,
        edge_excursions: edges,
        edge_time_s: f64::from(edges) * 0.4,
        collisions,
        max_speed_mph: 30.5,
    }
}

#[test]
fn a_collision_in_lap_4_fails_criterion_1() {
    let laps =
        [lap(90.0, 0, 0), lap(91.0, 0, 0), lap(90.5, 0, 0), lap(92.0, 0, 1), lap(90.0, 0, 0)];
    let v = judge(5, &laps, None);
    assert!(!v.pass);
    assert_eq!(v.reason, "collision in lap 4");
    // A run stopped by its collision mid-lap 4 has three laps and fails the same way.
    let v = judge(5, &laps[..3], Some(4));
    assert!(!v.pass && v.reason == "collision in lap 4", "{v:?}");
}

#[test]
fn edge_excursions_are_counted_not_failed_and_short_runs_fail() {
    let laps =
        [lap(90.0, 2, 0), lap(91.0, 0, 0), lap(90.5, 1, 0), lap(92.0, 0, 0), lap(90.0, 0, 0)];
    let v = judge(5, &laps, None);
    assert!(v.pass, "{v:?}");
    assert!(!v.edge_check, "the edge check reports the excursions");
    assert!(judge(5, &laps[..4], None).reason.contains("completed 4 of 5"));
    assert!(!judge(5, &laps[..4], None).pass);
    let clean = judge(5, &[lap(90.0, 0, 0); 5], None);
    assert!(clean.pass && clean.edge_check);
}

#[test]
fn the_max_stable_speed_is_the_highest_passing_speed() {
    let rows = [(30.0, true), (40.0, true), (50.0, false), (60.0, true), (70.0, false)];
    assert_eq!(max_stable_speed(rows), Some(60.0));
    assert_eq!(max_stable_speed([(30.0, false)]), None);
}

fn report(model: &str, mph: f64, pass: bool, alt: f64) -> EvalReport {
    let laps = vec![lap(alt, u32::from(!pass), 0); 5];
    EvalReport {
        model: model.into(),
        track: "speedway".into(),
        world: None,
        laps_requested: 5,
        set_speed_mph: Some(mph),
        speed_cap_mph: mph,
        verdict: judge(5, if pass { &laps } else { &laps[..2] }, None),
        alt_s: Some(alt),
        edge_excursions: 0,
        edge_excursions_per_lap: 0.0,
        edge_time_s: 0.0,
        mean_abs_offset_m: 0.4,
        max_speed_mph: mph + 0.5,
        sim_s: 500.0,
        wall_s: 20.0,
        interventions: None,
        incidents: Vec::new(),
        laps,
    }
}

#[test]
fn history_round_trips_and_tabulates_iterations() {
    let dir = tempfile::tempdir().unwrap();
    let ws = dir.path().join("ws");
    for r in [
        report("models/lap10.safetensors", 30.0, true, 195.8),
        report("models/lap10.safetensors", 40.0, false, 150.0),
        report("models/lap20.safetensors", 40.0, true, 150.2),
        report("models/lap20.safetensors", 50.0, true, 116.5),
    ] {
        record_eval(&ws, &r).unwrap();
    }
    // A kill mid-append leaves a torn line: it is skipped, with a warning naming it.
    std::fs::OpenOptions::new()
        .append(true)
        .open(ws.join(history::HISTORY))
        .and_then(|mut f| std::io::Write::write_all(&mut f, b"{\"kind\":\"eval\",\"at\":"))
        .unwrap();
    let (entries, warnings) = history::read(&ws);
    assert_eq!(entries.len(), 4);
    assert_eq!(warnings.len(), 1);
    assert!(warnings[0].contains("history.jsonl:5"), "{warnings:?}");
    let Entry::Eval { result, .. } = &entries[1] else { panic!("{:?}", entries[1]) };
    assert_eq!(**result, report("models/lap10.safetensors", 40.0, false, 150.0));
    let table = iterations(&entries);
    assert_eq!(table.len(), 2);
    assert_eq!(
        (table[0].iteration, table[0].max_stable_speed_mph, table[0].alt_s),
        (1, Some(30.0), Some(195.8))
    );
    assert_eq!(
        (table[1].max_stable_speed_mph, table[1].alt_s, table[1].evaluations),
        (Some(50.0), Some(116.5), 2)
    );
}

#[test]
fn the_history_plot_draws_one_point_per_passing_model() {
    let dir = tempfile::tempdir().unwrap();
    let ws = dir.path().join("ws");
    record_eval(&ws, &report("a.safetensors", 30.0, true, 195.8)).unwrap();
    record_eval(&ws, &report("b.safetensors", 50.0, true, 116.5)).unwrap();
    record_eval(&ws, &report("c.safetensors", 40.0, false, 150.0)).unwrap();
    let plot = |name: &str| {
        let path = dir.path().join(name);
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_pitwall"))
            .args(["history", "--workspace"])
            .arg(&ws)
            .arg("--plot")
            .arg(&path)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        std::fs::read(&path).unwrap()
    };
    let text = String::from_utf8(plot("plot.svg")).unwrap();
    assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"));
    // Two passing models in each of two panels, and each panel's legend dot.
    assert_eq!(text.matches("<circle").count(), 6, "{text}");
    // Models without training metadata: the x axis is the iteration.
    assert!(text.contains("Max stable speed") && text.contains("iteration"), "{text}");
    assert_eq!(&plot("plot.png")[..4], b"\x89PNG");
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_pitwall"))
        .args(["history", "--plot", "plot.txt", "--workspace"])
        .arg(&ws)
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("plots are written as .svg or .png"));
}

#[test]
fn a_sweep_with_its_speeds_side_by_side_gives_the_rows_of_one_speed_after_the_other() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("seeded.safetensors");
    let (varmap, _) = PilotNet::seeded(1).unwrap();
    Model::from_varmap(&varmap, ModelMeta::untrained()).unwrap().save(&path).unwrap();
    let config = EvalConfig {
        track: Track::builtin("speedway").unwrap(),
        laps: 1,
        set_speed_mph: None,
        speed_cap_mph: 0.0,
    };
    let speeds = [20.0, 30.0, 40.0, 50.0];
    let mut seen = Vec::new();
    let serial = sweep(&path, &config, &speeds, 1, |r| seen.push(r.set_speed_mph)).unwrap();
    assert_eq!(seen, speeds.map(Some), "one after the other, in order");
    let mut seen = Vec::new();
    let side_by_side = sweep(&path, &config, &speeds, 4, |r| seen.push(r.set_speed_mph)).unwrap();
    seen.sort_by(|a, b| a.partial_cmp(b).unwrap());
    assert_eq!(seen, speeds.map(Some), "every speed reported once");
    assert_eq!(serial.rows.len(), speeds.len());
    for (a, b) in serial.rows.iter().zip(&side_by_side.rows) {
        assert_eq!(a.set_speed_mph, b.set_speed_mph, "rows in the order of the speeds");
        assert_eq!(a.verdict, b.verdict);
        assert_eq!(a.laps, b.laps);
        assert_eq!(a.sim_s, b.sim_s, "the same run, to the frame");
        assert_eq!(a.mean_abs_offset_m, b.mean_abs_offset_m);
        assert!(a.sim_s > 1.0, "the model drove: {a:?}");
    }
    assert_eq!(serial.max_stable_speed_mph, side_by_side.max_stable_speed_mph);
}

#[test]
fn the_history_names_the_segments_where_evaluations_fail_most() {
    use pitwall::sim::race::{Incident, IncidentKind};
    use pitwall::sim::track::Segment;
    let at = |kind, lap, s_m, segment| Incident { kind, lap, s_m, segment, t_s: 0.0, before: None };
    let dir = tempfile::tempdir().unwrap();
    let mut first = report("models/a.safetensors", 50.0, false, 100.0);
    first.incidents = vec![
        at(IncidentKind::EdgeExcursion, 1, 300.0, Segment::Turn(1)),
        at(IncidentKind::EdgeExcursion, 2, 1500.0, Segment::Turn(3)),
        at(IncidentKind::Collision, 2, 1510.0, Segment::Turn(3)),
    ];
    let mut second = report("models/b.safetensors", 60.0, false, 95.0);
    second.incidents = vec![
        at(IncidentKind::EdgeExcursion, 1, 1490.0, Segment::Turn(3)),
        at(IncidentKind::Collision, 1, 1505.0, Segment::Turn(3)),
        at(IncidentKind::EdgeExcursion, 1, 900.0, Segment::Straight(Some(1))),
    ];
    for r in [&first, &second] {
        record_eval(dir.path(), r).unwrap();
    }
    let (entries, warnings) = history::read(dir.path());
    assert!(warnings.is_empty(), "{warnings:?}");
    let rows = history::failing_segments(&entries);
    let summary: Vec<(Segment, u32, u32, usize)> =
        rows.iter().map(|r| (r.segment, r.collisions, r.edge_excursions, r.runs)).collect();
    assert_eq!(
        summary,
        [
            (Segment::Turn(3), 2, 2, 2),
            (Segment::Turn(1), 0, 1, 1),
            (Segment::Straight(Some(1)), 0, 1, 1),
        ]
    );
    assert!(rows.iter().all(|r| r.track == "speedway"));
}
